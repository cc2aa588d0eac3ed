# The experiment as a Kubernetes Indexed Job: `completions` shards, `parallelism` at a time;
# each pod runs the shard JOB_COMPLETION_INDEX + 1 of `completions` (--shard i/n) and writes it
# to the shared volume; merge them when the Job has completed:
#
#   kubectl apply -f cluster/k8s_experiment.yaml
#   kubectl wait --for=condition=complete job/whereami-experiment --timeout=6h
#   scripts/whereami experiment merge /data/shards/* --out /data/merged    (where /data is)
#
# The image: Debian 12 with this checkout at /whereami, built once with
#   FROM debian:bookworm
#   COPY . /whereami
#   RUN /whereami/scripts/whereami build
# and pushed where the cluster pulls from (edit `image:`). `results` is a ReadWriteMany
# claim (NFS, CephFS, ...) that every pod mounts at /data. Keep EXPERIMENT_ARGS and
# `completions` the same for every pod of one experiment: merge refuses mixed ones.
apiVersion: batch/v1
kind: Job
metadata:
  name: whereami-experiment
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 8
  backoffLimit: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: shard
          image: registry.example.com/whereami:latest
          env:
            - name: SHARDS
              value: "8"             # = completions
            - name: EXPERIMENT_ARGS
              value: "--robot both --scenario paper --trials 100"
          command: ["/bin/bash", "-c"]
          args:
            - >-
              i=$((JOB_COMPLETION_INDEX + 1)) &&
              exec /whereami/scripts/whereami experiment $EXPERIMENT_ARGS --jobs 2
              --shard "$i/$SHARDS" --out "/data/shards/shard_$i" --no-screenshots
          resources:
            requests: {cpu: "2", memory: 4Gi}
            limits: {cpu: "2", memory: 4Gi}
          volumeMounts:
            - {name: results, mountPath: /data}
      volumes:
        - name: results
          persistentVolumeClaim:
            claimName: results
