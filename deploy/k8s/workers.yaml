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
      securityContext: {runAsNonRoot: true, runAsUser: 10001, runAsGroup: 10001, fsGroup: 10001}
      # The first SIGTERM lets the current unit finish and be handed in.
      terminationGracePeriodSeconds: 60
      initContainers:
        # Secret files (0440, group fsGroup) -> files of uid 10001, mode 0400.
        - name: tokens
          image: scoe
          imagePullPolicy: IfNotPresent
          command:
            - /bin/sh
            - -ec
            - >-
              umask 077; rm -f /run/scoe/*;
              cat /etc/scoe/worker/token > /run/scoe/token;
              chmod 0400 /run/scoe/token
          volumeMounts:
            - {name: worker-token, mountPath: /etc/scoe/worker, readOnly: true}
            - {name: tokens, mountPath: /run/scoe}
      containers:
        - name: learner
          image: scoe
          imagePullPolicy: IfNotPresent
          command:
            - scoe-worker
            - --server=scoe-server:50051
            - --role=learner
            - --token-file=/run/scoe/token
          resources:
            requests: {cpu: "1", memory: 512Mi}
          volumeMounts:
            - {name: tokens, mountPath: /run/scoe, readOnly: true}
      volumes:
        - name: tokens
          emptyDir: {medium: Memory, sizeLimit: 1Mi}
        - name: worker-token
          secret: {secretName: scoe-worker-token, defaultMode: 0440}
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
      securityContext: {runAsNonRoot: true, runAsUser: 10001, runAsGroup: 10001, fsGroup: 10001}
      terminationGracePeriodSeconds: 60
      initContainers:
        # Secret files (0440, group fsGroup) -> files of uid 10001, mode 0400.
        - name: tokens
          image: scoe
          imagePullPolicy: IfNotPresent
          command:
            - /bin/sh
            - -ec
            - >-
              umask 077; rm -f /run/scoe/*;
              cat /etc/scoe/worker/token > /run/scoe/token;
              chmod 0400 /run/scoe/token
          volumeMounts:
            - {name: worker-token, mountPath: /etc/scoe/worker, readOnly: true}
            - {name: tokens, mountPath: /run/scoe}
      containers:
        - name: evaluator
          image: scoe
          imagePullPolicy: IfNotPresent
          command:
            - scoe-worker
            - --server=scoe-server:50051
            - --role=evaluator
            - --token-file=/run/scoe/token
          resources:
            requests: {cpu: "1", memory: 256Mi}
          volumeMounts:
            - {name: tokens, mountPath: /run/scoe, readOnly: true}
      volumes:
        - name: tokens
          emptyDir: {medium: Memory, sizeLimit: 1Mi}
        - name: worker-token
          secret: {secretName: scoe-worker-token, defaultMode: 0440}
