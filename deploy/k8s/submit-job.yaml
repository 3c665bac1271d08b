# Submits the quick SCoE experiment once (prints the job id in its log):
#   kubectl logs job/scoe-submit-quick
# Follow it from the server's pod:
#   kubectl exec scoe-server-0 -- scoe watch j1 --token-file=/run/scoe/admin-token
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
      securityContext: {runAsNonRoot: true, runAsUser: 10001, runAsGroup: 10001, fsGroup: 10001}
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
              cat /etc/scoe/admin/token > /run/scoe/token;
              chmod 0400 /run/scoe/token
          volumeMounts:
            - {name: admin-token, mountPath: /etc/scoe/admin, readOnly: true}
            - {name: tokens, mountPath: /run/scoe}
      containers:
        - name: submit
          image: scoe
          imagePullPolicy: IfNotPresent
          command:
            - scoe
            - submit
            - --server=scoe-server:50051
            - --token-file=/run/scoe/token
            - --preset=quick
            - --mode=scoe
            - --seed=1
            - --name=quick-k8s
          volumeMounts:
            - {name: tokens, mountPath: /run/scoe, readOnly: true}
      volumes:
        - name: tokens
          emptyDir: {medium: Memory, sizeLimit: 1Mi}
        - name: admin-token
          secret: {secretName: scoe-admin-token, defaultMode: 0440}
