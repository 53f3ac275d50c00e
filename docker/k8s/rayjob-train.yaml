# Submit `train` to the running RayCluster "rex": kubectl create -f docker/k8s/rayjob-train.yaml
apiVersion: ray.io/v1
kind: RayJob
metadata:
  generateName: rex-train-
  labels: {app.kubernetes.io/name: rex, rex/job: train}
spec:
  clusterSelector:
    ray.io/cluster: rex
  entrypoint: python jobs/train.py --data /data/tsptw20 --model configs/model/ec_scbce.yaml output=/runs/ec_scbce-tsptw20
  # training runs in the driver: give it a whole worker (8 CPUs); on a GPU worker group add
  # entrypointNumGpus: 1 and trainer.accelerator=auto picks the GPU
  entrypointNumCpus: 8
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
