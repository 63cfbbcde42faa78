# The coordinator: one replica (one coordinator per data directory; it takes a lock), its job
# store and BRDF databases on a persistent volume. gRPC is TLS with tokens (certificate, key and
# tokens file from the Secret gonio-coordinator-tls, secret.yaml); kubelet's gRPC probes cannot
# speak TLS, so liveness and readiness read the plain-HTTP metrics page, which holds counts only
# and is also what Prometheus scrapes for the HPA (worker-hpa.yaml).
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
    - name: metrics
      port: 9090
      targetPort: metrics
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
            - --tls-cert=/etc/gonio/tls/tls.crt
            - --tls-key=/etc/gonio/tls/tls.key
            - --tokens=/etc/gonio/tls/tokens
            - --metrics-listen=0.0.0.0:9090
            - --metrics-any-address
          ports:
            - name: grpc
              containerPort: 50051
            - name: metrics
              containerPort: 9090
          readinessProbe:
            httpGet:
              path: /metrics
              port: metrics
            periodSeconds: 5
          livenessProbe:
            httpGet:
              path: /metrics
              port: metrics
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
            - name: tls
              mountPath: /etc/gonio/tls
              readOnly: true
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: tls
          secret:
            secretName: gonio-coordinator-tls
            defaultMode: 0440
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
