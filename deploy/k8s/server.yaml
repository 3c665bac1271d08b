# scoe-server: one replica (it is the single source of truth), its data
# directory on a PersistentVolumeClaim so jobs resume after a restart, probes
# on its grpc.health.v1 service.
apiVersion: v1
kind: Service
metadata:
  name: scoe-server
  labels: {app: scoe-server}
spec:
  selector: {app: scoe-server}
  ports:
    - {name: grpc, port: 50051, targetPort: grpc}
    - {name: metrics, port: 9100, targetPort: metrics}
    - {name: http, port: 8080, targetPort: http}  # the Lab (web view)
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: scoe-server
spec:
  serviceName: scoe-server
  replicas: 1
  selector:
    matchLabels: {app: scoe-server}
  template:
    metadata:
      labels: {app: scoe-server}
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9100"
    spec:
      securityContext: {runAsNonRoot: true, runAsUser: 10001, runAsGroup: 10001, fsGroup: 10001}
      # SIGTERM: the server writes its last checkpoint and stops.
      terminationGracePeriodSeconds: 30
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
              a=$(cat /etc/scoe/admin/token); w=$(cat /etc/scoe/worker/token);
              printf 'admin %s\nworker %s\n' "$a" "$w" > /run/scoe/tokens;
              printf '%s\n' "$a" > /run/scoe/admin-token;
              chmod 0400 /run/scoe/tokens /run/scoe/admin-token
          volumeMounts:
            - {name: admin-token, mountPath: /etc/scoe/admin, readOnly: true}
            - {name: worker-token, mountPath: /etc/scoe/worker, readOnly: true}
            - {name: tokens, mountPath: /run/scoe}
      containers:
        - name: server
          image: scoe
          imagePullPolicy: IfNotPresent
          command:
            - scoe-server
            - --listen=0.0.0.0:50051
            - --data-dir=/data
            - --metrics-listen=0.0.0.0:9100
            - --http-listen=0.0.0.0:8080
            - --lease-seconds=30
            - --tokens-file=/run/scoe/tokens
          ports:
            - {name: grpc, containerPort: 50051}
            - {name: metrics, containerPort: 9100}
            - {name: http, containerPort: 8080}
          readinessProbe:
            exec:
              command: [scoe, health, --server=127.0.0.1:50051, --timeout=3]
            periodSeconds: 5
            timeoutSeconds: 4
          livenessProbe:
            exec:
              command: [scoe, health, --server=127.0.0.1:50051, --timeout=3]
            initialDelaySeconds: 10
            periodSeconds: 10
            timeoutSeconds: 4
            failureThreshold: 3
          resources:
            requests: {cpu: 500m, memory: 512Mi}
          volumeMounts:
            - {name: data, mountPath: /data}
            - {name: tokens, mountPath: /run/scoe, readOnly: true}
      volumes:
        - name: tokens
          emptyDir: {medium: Memory, sizeLimit: 1Mi}
        - name: admin-token
          secret: {secretName: scoe-admin-token, defaultMode: 0440}
        - name: worker-token
          secret: {secretName: scoe-worker-token, defaultMode: 0440}
  volumeClaimTemplates:
    - metadata: {name: data}
      spec:
        accessModes: [ReadWriteOnce]
        resources:
          requests: {storage: 2Gi}
