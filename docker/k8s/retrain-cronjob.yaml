# Nightly retraining: submits jobs/retrain.py to the RayCluster "rex". The job trains a
# candidate on the shards that arrived since the champion was trained and promotes it in
# the MLflow registry only if it is better (see jobs/retrain.py); concurrencyPolicy Forbid
# keeps two runs from overlapping, the registry check guards the rest.
apiVersion: batch/v1
kind: CronJob
metadata:
  name: rex-retrain
  labels: {app.kubernetes.io/name: rex}
spec:
  schedule: "0 3 * * *"
  concurrencyPolicy: Forbid
  successfulJobsHistoryLimit: 3
  failedJobsHistoryLimit: 5
  jobTemplate:
    spec:
      backoffLimit: 1
      template:
        spec:
          restartPolicy: Never
          securityContext: {runAsUser: 1000, runAsGroup: 1000, runAsNonRoot: true}
          containers:
            - name: submit
              image: rex:cpu
              command:
                - ray
                - job
                - submit
                - --address=http://rex-head-svc:8265
                - --working-dir=/opt/rex
                - --
                - python
                - jobs/retrain.py
                - --data=/data/tsptw20
                - --model=configs/model/ec_scbce.yaml
                - --name=ec-tsptw20
                - output=/runs/retrain-tsptw20
              env:
                - {name: MLFLOW_TRACKING_URI, value: "http://rex-mlflow:5000"}
              resources:
                requests: {cpu: 100m, memory: 256Mi}
                limits: {cpu: 500m, memory: 512Mi}
