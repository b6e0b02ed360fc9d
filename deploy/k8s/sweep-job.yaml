# A sweep as an Indexed Job: pod k runs run k of the sweep (`JOB_COMPLETION_INDEX`), all against the
# section service behind the ingress, writing into one shared volume (docs/scale-out.md). A retried pod
# writes its run through a staging folder and a rename, so it overwrites nothing another pod wrote.
# Set `completions` to the sweep's run count (`dynamics-engine sweep SWEEP.json --check` prints it).
apiVersion: batch/v1
kind: Job
metadata:
  name: vamflex-sweep-four-bar
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 4
  backoffLimitPerIndex: 2
  maxFailedIndexes: 8
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: run
          image: registry.example.org/vamflex/dynamics-engine:0.1.0
          args:
            - sweep
            - /sweeps/four-bar-sweep.json
            - --out
            - /results/four-bar-sweep
            - --service
            - http://vamflex-sections:8720
          env:
            - name: RAYON_NUM_THREADS
              value: "1"
          resources:
            requests:
              cpu: "1"
              memory: 512Mi
          volumeMounts:
            - name: sweeps
              mountPath: /sweeps
              readOnly: true
            - name: results
              mountPath: /results
      volumes:
        - name: sweeps
          configMap:
            name: vamflex-sweep-files
        - name: results
          persistentVolumeClaim:
            claimName: vamflex-results
---
# The results volume the runs share: ReadWriteMany (NFS, CephFS, EFS...), since pods run on several nodes.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: vamflex-results
spec:
  accessModes:
    - ReadWriteMany
  resources:
    requests:
      storage: 50Gi
