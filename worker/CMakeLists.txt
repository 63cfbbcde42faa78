# worker: targets are added here.
