# The coordinator: one replica (one coordinator per data directory; it takes a lock), its job
# store and BRDF databases on a persistent volume, liveness and readiness from grpc.health.v1.
apiVersion: v1
kind: Service
metadata:
  name: gonio-coordinator
spec:
  selector:
    app.kubernetes.io/name: gonio-coordinator
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: gonio-coordinator
spec:
  serviceName: gonio-coordinator
  replicas: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: gonio-coordinator
  template:
    metadata:
      labels:
        app.kubernetes.io/name: gonio-coordinator
    spec:
      # SIGTERM drains for --drain-seconds and checkpoints the store; leave room for that.
      terminationGracePeriodSeconds: 60
      securityContext:
        runAsUser: 999
        runAsGroup: 999
        fsGroup: 999
        runAsNonRoot: true
      containers:
        - name: coordinator
          image: gonio
          command: ["gonio-coordinator"]
          args:
            - --listen=0.0.0.0:50051
            - --data-dir=/var/lib/gonio
            - --lease-seconds=30
            - --max-attempts=3
            - --drain-seconds=20
            # Plaintext inside the cluster network; for TLS and tokens mount a Secret and use
            # --tls-cert, --tls-key and --tokens instead (README, "TLS and tokens").
            - --insecure
          ports:
            - name: grpc
              containerPort: 50051
          readinessProbe:
            grpc:
              port: 50051
              service: gonio.proto.WorkerService
            periodSeconds: 5
          livenessProbe:
            grpc:
              port: 50051
            initialDelaySeconds: 10
            periodSeconds: 10
            failureThreshold: 6
          resources:
            requests:
              cpu: "1"
              memory: 512Mi
            limits:
              memory: 4Gi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: data
              mountPath: /var/lib/gonio
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: tmp
          emptyDir: {}
  volumeClaimTemplates:
    - metadata:
        name: data
      spec:
        accessModes: ["ReadWriteOnce"]
        resources:
          requests:
            storage: 20Gi
