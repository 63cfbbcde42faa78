# Scale workers on queue depth: the number of QUEUED tasks, gonio_queued_tasks on the
# coordinator's /metrics (port "metrics" of the gonio-coordinator Service), exported under the same
# name as an external metric by a metrics adapter (for example prometheus-adapter scraping it).
# tests/deploy/check_recipes.py checks the name against a running coordinator's page. Without such an adapter, delete this file from kustomization.yaml and scale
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
          name: gonio_queued_tasks
        target:
          type: AverageValue
          averageValue: "4"
  behavior:
    scaleDown:
      stabilizationWindowSeconds: 300
