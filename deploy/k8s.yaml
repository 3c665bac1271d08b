# scoe-server (a StatefulSet with a persistent data directory) and a
# Deployment of evaluators plus one learner. Untested sketch; image "scoe"
# from deploy/Dockerfile.
apiVersion: v1
kind: Service
metadata: {name: scoe-server}
spec:
  selector: {app: scoe-server}
  ports: [{name: grpc, port: 50051}, {name: metrics, port: 9100}]
---
apiVersion: apps/v1
kind: StatefulSet
metadata: {name: scoe-server}
spec:
  serviceName: scoe-server
  replicas: 1
  selector: {matchLabels: {app: scoe-server}}
  template:
    metadata: {labels: {app: scoe-server}}
    spec:
      containers:
        - name: server
          image: scoe
          ports: [{containerPort: 50051}, {containerPort: 9100}]
          volumeMounts: [{name: data, mountPath: /data}]
  volumeClaimTemplates:
    - metadata: {name: data}
      spec: {accessModes: [ReadWriteOnce], resources: {requests: {storage: 1Gi}}}
---
apiVersion: apps/v1
kind: Deployment
metadata: {name: scoe-learner}
spec:
  replicas: 1
  selector: {matchLabels: {app: scoe-learner}}
  template:
    metadata: {labels: {app: scoe-learner}}
    spec:
      terminationGracePeriodSeconds: 60
      containers:
        - name: learner
          image: scoe
          command: [scoe-worker, --server, "scoe-server:50051", --role, learner]
---
apiVersion: apps/v1
kind: Deployment
metadata: {name: scoe-evaluator}
spec:
  replicas: 4
  selector: {matchLabels: {app: scoe-evaluator}}
  template:
    metadata: {labels: {app: scoe-evaluator}}
    spec:
      terminationGracePeriodSeconds: 60
      containers:
        - name: evaluator
          image: scoe
          command: [scoe-worker, --server, "scoe-server:50051", --role, evaluator]
