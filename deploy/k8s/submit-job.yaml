# Submits the quick SCoE experiment once (prints the job id in its log):
#   kubectl logs job/scoe-submit-quick
# Follow it from the server's pod:
#   kubectl exec scoe-server-0 -- scoe watch j1 --token-file=/etc/scoe/token/token
apiVersion: batch/v1
kind: Job
metadata:
  name: scoe-submit-quick
spec:
  # Never retried: a retry after a successful submit would start a second job.
  backoffLimit: 0
  template:
    spec:
      restartPolicy: Never
      securityContext: {runAsNonRoot: true, runAsUser: 10001, runAsGroup: 10001}
      containers:
        - name: submit
          image: scoe
          imagePullPolicy: IfNotPresent
          command:
            - scoe
            - submit
            - --server=scoe-server:50051
            - --token-file=/etc/scoe/token/token
            - --preset=quick
            - --mode=scoe
            - --seed=1
            - --name=quick-k8s
          volumeMounts:
            - {name: token, mountPath: /etc/scoe/token, readOnly: true}
      volumes:
        - name: token
          secret: {secretName: scoe-token}
