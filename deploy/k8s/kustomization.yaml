# SCoE on Kubernetes: scoe-server (StatefulSet + PersistentVolumeClaim +
# Service), a learner and evaluators (Deployments), and a Job that submits the
# quick experiment. `kubectl apply -k deploy/k8s` after writing the tokens
# (docs/distributed.md, "Security"): an admin token (the CLI, the Lab) and a
# worker token (the learner and evaluators), each its own Secret:
#   (umask 077; head -c 32 /dev/urandom | base64 > deploy/k8s/admin-token;
#    head -c 32 /dev/urandom | base64 > deploy/k8s/worker-token)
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
  # Each pod mounts only the Secrets of its role; an init container copies
  # them to an in-memory emptyDir as files the pod's user owns with mode
  # 0400 (a Secret volume with fsGroup is group-readable, which the binaries
  # refuse: kubernetes/kubernetes#57923).
  - name: scoe-admin-token
    files: [token=admin-token]
  - name: scoe-worker-token
    files: [token=worker-token]
generatorOptions:
  disableNameSuffixHash: true
images:
  - name: scoe
    newTag: latest
