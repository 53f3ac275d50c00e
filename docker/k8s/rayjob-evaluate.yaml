# Submit `evaluate` to the running RayCluster "rex": kubectl create -f docker/k8s/rayjob-evaluate.yaml
apiVersion: ray.io/v1
kind: RayJob
metadata:
  generateName: rex-evaluate-
  labels: {app.kubernetes.io/name: rex, rex/job: evaluate}
spec:
  clusterSelector:
    ray.io/cluster: rex
  entrypoint: python jobs/evaluate.py --data /data/tsptw20 --run /runs/ec_scbce-tsptw20 output=/runs/eval-tsptw20
  # the classifier forward and the annotator baselines run in the driver
  entrypointNumCpus: 4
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
