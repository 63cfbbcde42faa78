# storage: targets are added here.
