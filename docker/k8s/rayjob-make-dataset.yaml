# Submit `make_dataset` to the running RayCluster "rex": kubectl create -f docker/k8s/rayjob-make-dataset.yaml
apiVersion: ray.io/v1
kind: RayJob
metadata:
  generateName: rex-make-dataset-
  labels: {app.kubernetes.io/name: rex, rex/job: make-dataset}
spec:
  clusterSelector:
    ray.io/cluster: rex
  entrypoint: python jobs/make_dataset.py --config configs/data/tsptw20.yaml --workers 64 output=/data/tsptw20
  # the driver only hands out shards and writes them: one CPU on a worker (the head has none)
  entrypointNumCpus: 1
  runtimeEnvYAML: |
    working_dir: /opt/rex
    env_vars:
      MLFLOW_TRACKING_URI: http://rex-mlflow:5000
  submissionMode: K8sJobMode
  submitterPodTemplate:
    spec:
      restartPolicy: Never
      securityContext: {runAsUser: 1000, runAsGroup: 1000}
      containers:
        - name: submitter
          image: rex:cpu
