# Workers are stateless and pull work: scale evaluators with
#   kubectl scale deployment/scoe-evaluator --replicas=N
# Each requests one core (an evaluator runs one thread of lockstep episodes).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: scoe-learner
spec:
  replicas: 1
  selector:
    matchLabels: {app: scoe-learner}
  template:
    metadata:
      labels: {app: scoe-learner}
    spec:
      securityContext: {runAsNonRoot: true, runAsUser: 10001, runAsGroup: 10001}
      # The first SIGTERM lets the current unit finish and be handed in.
      terminationGracePeriodSeconds: 60
      containers:
        - name: learner
          image: scoe
          imagePullPolicy: IfNotPresent
          command:
            - scoe-worker
            - --server=scoe-server:50051
            - --role=learner
            - --token-file=/etc/scoe/token/token
          resources:
            requests: {cpu: "1", memory: 512Mi}
          volumeMounts:
            - {name: token, mountPath: /etc/scoe/token, readOnly: true}
      volumes:
        - name: token
          secret: {secretName: scoe-token}
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: scoe-evaluator
spec:
  replicas: 2
  selector:
    matchLabels: {app: scoe-evaluator}
  template:
    metadata:
      labels: {app: scoe-evaluator}
    spec:
      securityContext: {runAsNonRoot: true, runAsUser: 10001, runAsGroup: 10001}
      terminationGracePeriodSeconds: 60
      containers:
        - name: evaluator
          image: scoe
          imagePullPolicy: IfNotPresent
          command:
            - scoe-worker
            - --server=scoe-server:50051
            - --role=evaluator
            - --token-file=/etc/scoe/token/token
          resources:
            requests: {cpu: "1", memory: 256Mi}
          volumeMounts:
            - {name: token, mountPath: /etc/scoe/token, readOnly: true}
      volumes:
        - name: token
          secret: {secretName: scoe-token}
