# Workers: stateless, any number. Each pod runs one gonio-worker with as many threads as the CPUs
# it requests; on SIGTERM (scale down, rollout, eviction) it hands its task back and exits 0.
# It trusts the coordinator's certificate through the CA in the Secret gonio-worker-credentials
# and presents the worker token from it (secret.yaml).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: gonio-worker
spec:
  replicas: 2
  selector:
    matchLabels:
      app.kubernetes.io/name: gonio-worker
  template:
    metadata:
      labels:
        app.kubernetes.io/name: gonio-worker
    spec:
      terminationGracePeriodSeconds: 30
      securityContext:
        runAsUser: 999
        runAsGroup: 999
        runAsNonRoot: true
      containers:
        - name: worker
          image: gonio
          command: ["gonio-worker"]
          args:
            - --threads=$(GONIO_THREADS)
            - --name=$(POD_NAME)
            - --tls-ca=/etc/gonio/credentials/ca.crt
            - --token-file=/etc/gonio/credentials/token
          env:
            - name: GONIO_COORDINATOR
              value: gonio-coordinator:50051
            - name: GONIO_THREADS
              value: "2"
            - name: POD_NAME
              valueFrom:
                fieldRef:
                  fieldPath: metadata.name
          resources:
            requests:
              cpu: "2"
              memory: 256Mi
            limits:
              cpu: "2"
              memory: 2Gi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: credentials
              mountPath: /etc/gonio/credentials
              readOnly: true
      volumes:
        - name: credentials
          secret:
            secretName: gonio-worker-credentials
            defaultMode: 0440
