# Scale workers on queue depth: the number of QUEUED tasks, exported by a metrics adapter (for
# example prometheus-adapter over the coordinator's /metrics) as the external metric
# gonio_tasks_queued. Without such an adapter, delete this file from kustomization.yaml and scale
# by hand. Each worker is meant to keep about 4 tasks of backlog.
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: gonio-worker
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: gonio-worker
  minReplicas: 1
  maxReplicas: 200
  metrics:
    - type: External
      external:
        metric:
          name: gonio_tasks_queued
        target:
          type: AverageValue
          averageValue: "4"
  behavior:
    scaleDown:
      stabilizationWindowSeconds: 300
