# MLflow tracking server (PostgreSQL backend given by the secret rex-mlflow-db, artifacts on a
# volume, proxied over HTTP) and its Service "rex-mlflow" that jobs and pods log to.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: rex-mlflow
  labels: {app.kubernetes.io/name: rex-mlflow}
spec:
  replicas: 1
  selector:
    matchLabels: {app.kubernetes.io/name: rex-mlflow}
  template:
    metadata:
      labels: {app.kubernetes.io/name: rex-mlflow}
    spec:
      securityContext: {runAsUser: 1000, runAsGroup: 1000, fsGroup: 1000}
      containers:
        - name: mlflow
          image: rex:cpu
          command: ["/bin/sh", "-c"]
          args:
            - >-
              mlflow server --host 0.0.0.0 --port 5000 --workers 1
              --backend-store-uri "$(MLFLOW_DB_URI)" --artifacts-destination /mlartifacts
          env:
            - {name: MLFLOW_SERVER_ENABLE_JOB_EXECUTION, value: "false"}
            - name: MLFLOW_DB_URI
              valueFrom:
                secretKeyRef: {name: rex-mlflow-db, key: uri}
          ports:
            - {containerPort: 5000, name: http}
          readinessProbe:
            httpGet: {path: /health, port: 5000}
            periodSeconds: 10
          resources:
            requests: {cpu: 500m, memory: 1Gi}
            limits: {cpu: "1", memory: 2Gi}
          volumeMounts:
            - {name: artifacts, mountPath: /mlartifacts}
      volumes:
        - name: artifacts
          persistentVolumeClaim: {claimName: rex-runs}
---
apiVersion: v1
kind: Service
metadata:
  name: rex-mlflow
  labels: {app.kubernetes.io/name: rex-mlflow}
spec:
  selector: {app.kubernetes.io/name: rex-mlflow}
  ports:
    - {name: http, port: 5000, targetPort: 5000}
