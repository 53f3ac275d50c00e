# A KubeRay cluster running the rex image: one head, autoscaled CPU workers.
# kubectl apply -f docker/k8s/storage.yaml -f docker/k8s/raycluster.yaml
apiVersion: ray.io/v1
kind: RayCluster
metadata:
  name: rex
  labels: {app.kubernetes.io/name: rex}
spec:
  rayVersion: "2.61.0"
  enableInTreeAutoscaling: true
  headGroupSpec:
    rayStartParams:
      dashboard-host: "0.0.0.0"
      num-cpus: "0"  # the head schedules, workers make shards
    template:
      spec:
        securityContext: {runAsUser: 1000, runAsGroup: 1000, fsGroup: 1000}
        containers:
          - name: ray-head
            image: rex:cpu
            env:
              - {name: MLFLOW_TRACKING_URI, value: "http://rex-mlflow:5000"}
            ports:
              - {containerPort: 6379, name: gcs}
              - {containerPort: 8265, name: dashboard}
              - {containerPort: 10001, name: client}
            resources:
              requests: {cpu: "2", memory: 8Gi}
              limits: {cpu: "2", memory: 8Gi}
            volumeMounts:
              - {name: data, mountPath: /data}
              - {name: runs, mountPath: /runs}
        volumes:
          - name: data
            persistentVolumeClaim: {claimName: rex-data}
          - name: runs
            persistentVolumeClaim: {claimName: rex-runs}
  workerGroupSpecs:
    - groupName: cpu
      replicas: 4
      minReplicas: 1
      maxReplicas: 32
      rayStartParams: {}
      template:
        spec:
          securityContext: {runAsUser: 1000, runAsGroup: 1000, fsGroup: 1000}
          containers:
            - name: ray-worker
              image: rex:cpu
              env:
                - {name: MLFLOW_TRACKING_URI, value: "http://rex-mlflow:5000"}
              resources:
                requests: {cpu: "8", memory: 16Gi}
                limits: {cpu: "8", memory: 16Gi}
              volumeMounts:
                - {name: data, mountPath: /data}
                - {name: runs, mountPath: /runs}
          volumes:
            - name: data
              persistentVolumeClaim: {claimName: rex-data}
            - name: runs
              persistentVolumeClaim: {claimName: rex-runs}
