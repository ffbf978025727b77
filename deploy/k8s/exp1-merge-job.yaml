# The merge step of deploy/k8s/exp1-indexed-job.yaml: apply once job/dsr-exp1-shards is complete.
apiVersion: batch/v1
kind: Job
metadata:
  name: dsr-exp1-merge
spec:
  backoffLimit: 0                    # a merge error (missing/duplicate shard, config mismatch) is final
  template:
    spec:
      restartPolicy: Never
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: dsr-exp1-data
      containers:
        - name: merge
          image: segicp-dsr:latest
          command: ["/bin/sh", "-c"]
          args:
            # One directory per shard index 0..N-1.
            - dsr merge /data/exp1/merged /data/exp1/shard-0 /data/exp1/shard-1 /data/exp1/shard-2 /data/exp1/shard-3
          volumeMounts:
            - { name: data, mountPath: /data }
