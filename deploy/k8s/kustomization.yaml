# SCoE on Kubernetes: scoe-server (StatefulSet + PersistentVolumeClaim +
# Service), a learner and evaluators (Deployments), and a Job that submits the
# quick experiment. `kubectl apply -k deploy/k8s` after writing the token:
#   head -c 32 /dev/urandom | base64 > deploy/k8s/token
# The image is the one deploy/Dockerfile builds (scoe:latest); push it to your
# registry and set `images:` below to its name there.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
commonLabels:
  app.kubernetes.io/part-of: scoe
resources:
  - server.yaml
  - workers.yaml
  - submit-job.yaml
secretGenerator:
  # Mounted as a file (/etc/scoe/token/token) by every pod.
  - name: scoe-token
    files: [token]
generatorOptions:
  disableNameSuffixHash: true
images:
  - name: scoe
    newTag: latest
