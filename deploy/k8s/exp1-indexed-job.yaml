# Experiment 1 on Kubernetes: an Indexed Job runs one shard per completion index
# (`dsr exp1 --shard $JOB_COMPLETION_INDEX/N`) into a shared volume; a second Job merges them.
#
#   docker build -f deploy/Dockerfile -t segicp-dsr:latest .   # and push it where the cluster pulls from
#   kubectl apply -f deploy/k8s/exp1-indexed-job.yaml           # PVC + calibration + shards
#   kubectl wait --for=condition=complete --timeout=4h job/dsr-exp1-shards
#   kubectl apply -f deploy/k8s/exp1-merge-job.yaml
#   kubectl cp <any pod on the volume>:/data/exp1/merged ./exp1-merged
#
# N appears three times below (completions, the SHARDS variable, the merge Job's list); keep them equal.
# A failed index is retried by the Job (backoffLimitPerIndex); `dsr merge` reports a missing or duplicated
# shard and shards run with different arguments.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: dsr-exp1-data
spec:
  accessModes: ["ReadWriteMany"]     # every shard pod writes its own directory on the same volume
  resources:
    requests:
      storage: 5Gi
---
apiVersion: batch/v1
kind: Job
metadata:
  name: dsr-exp1-shards
spec:
  completionMode: Indexed
  completions: 4                     # N shards
  parallelism: 4
  backoffLimitPerIndex: 2
  template:
    spec:
      restartPolicy: Never
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: dsr-exp1-data
      initContainers:
        # Calibrate the Kinect once; every index waits for the file (only index 0 writes it).
        - name: calibration
          image: segicp-dsr:latest
          command: ["/bin/sh", "-c"]
          args:
            - |
              set -e
              f=/data/exp1/calibration/kinect1_device_0.toml
              mkdir -p /data/exp1/calibration
              if [ "$JOB_COMPLETION_INDEX" = "0" ] && [ ! -f "$f" ]; then
                dsr calibrate --device-seed 0 --out "$f.tmp.toml" && mv "$f.tmp.toml" "$f"
              fi
              until [ -f "$f" ]; do sleep 5; done
          volumeMounts:
            - { name: data, mountPath: /data }
      containers:
        - name: exp1
          image: segicp-dsr:latest
          env:
            - name: SHARDS
              value: "4"               # N shards
            - name: RAYON_NUM_THREADS
              value: "4"
          command: ["/bin/sh", "-c"]
          args:
            - >-
              dsr exp1 --shard "$JOB_COMPLETION_INDEX/$SHARDS"
              --out "/data/exp1/shard-$JOB_COMPLETION_INDEX"
              --calibration-file /data/exp1/calibration/kinect1_device_0.toml
          resources:
            requests: { cpu: "4", memory: 3Gi }
            limits: { memory: 6Gi }
          volumeMounts:
            - { name: data, mountPath: /data }
