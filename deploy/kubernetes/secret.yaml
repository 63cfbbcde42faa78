# The coordinator's TLS certificate and key, the tokens file (lines TOKEN ROLE NAME, README "TLS
# and tokens"), and what workers need: the CA that signed the certificate and a worker token.
# Replace every REPLACE-ME before applying, or create the Secrets from files instead:
#   kubectl create secret generic gonio-coordinator-tls --from-file=tls.crt=server.pem \
#       --from-file=tls.key=server.key --from-file=tokens=tokens
#   kubectl create secret generic gonio-worker-credentials --from-file=ca.crt=ca.pem \
#       --from-file=token=worker.token
# The certificate must name the Service, gonio-coordinator (workers connect to that name).
apiVersion: v1
kind: Secret
metadata:
  name: gonio-coordinator-tls
type: Opaque
stringData:
  tls.crt: "REPLACE-ME (PEM certificate chain for gonio-coordinator)"
  tls.key: "REPLACE-ME (PEM private key)"
  tokens: "REPLACE-ME (one line per token: TOKEN ROLE NAME)"
---
apiVersion: v1
kind: Secret
metadata:
  name: gonio-worker-credentials
type: Opaque
stringData:
  ca.crt: "REPLACE-ME (PEM CA that signed the coordinator's certificate)"
  token: "REPLACE-ME (a token of role worker from the tokens file)"
