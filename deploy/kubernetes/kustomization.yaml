# gonio on Kubernetes: one coordinator (StatefulSet with a persistent volume, a Service) and a
# Deployment of workers, scaled by hand (kubectl scale deployment/gonio-worker --replicas=N) or
# by the HorizontalPodAutoscaler in worker-hpa.yaml. Apply with `kubectl apply -k deploy/kubernetes`
# after building and pushing the image of deploy/Dockerfile (README, "Running on many machines").
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
labels:
  - pairs:
      app.kubernetes.io/part-of: gonio
resources:
  - secret.yaml
  - coordinator.yaml
  - worker.yaml
  - worker-hpa.yaml
images:
  - name: gonio
    newTag: latest
