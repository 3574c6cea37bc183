# Merge the parts of /data/$RUN once the Indexed Job is complete
# (kubectl wait --for=condition=complete job/caustica-parts first: a Job
# cannot depend on another Job by itself). caustica merge refuses missing,
# duplicated and foreign parts and then writes nothing.
apiVersion: batch/v1
kind: Job
metadata:
  name: caustica-merge
spec:
  backoffLimit: 1
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: caustica:latest
          command: ["/bin/sh", "-c"]
          args:
            - >-
              caustica merge /data/$RUN/part-*.exr -o /data/$RUN/merged.exr &&
              caustica merge /data/$RUN/part-*.exr -o /data/$RUN/merged.png
          env:
            - name: RUN
              value: cornell-1024
          volumeMounts:
            - name: data
              mountPath: /data
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: caustica-data
