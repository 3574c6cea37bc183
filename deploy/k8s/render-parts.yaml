# N parts of one render as an Indexed Job: pod I renders part I of N
# (JOB_COMPLETION_INDEX) into /data/$RUN/part-I.exr on the shared volume.
# completions = parallelism bound = PARTS; change all three together.
#   kubectl apply -f volume.yaml -f render-parts.yaml
#   kubectl wait --for=condition=complete job/caustica-parts --timeout=24h
#   kubectl apply -f merge.yaml
apiVersion: batch/v1
kind: Job
metadata:
  name: caustica-parts
spec:
  completionMode: Indexed
  completions: 4
  parallelism: 4
  backoffLimitPerIndex: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: part
          image: caustica:latest
          command: ["/usr/local/bin/caustica-render-part"]
          env:
            - name: PARTS
              value: "4"
            - name: SPP
              value: "1024"
            - name: SCENE
              value: /opt/caustica/scenes/cornell-box.xml
            - name: RUN
              value: cornell-1024
            - name: ARGS
              value: "--integrator photonmapper --threads 4"
            # With the preprocess built once (see the README):
            # - name: PREPROCESS
            #   value: /data/cornell-1024/preprocess.bin
          resources:
            requests:
              cpu: "4"
              memory: 2Gi
            limits:
              memory: 4Gi
          volumeMounts:
            - name: data
              mountPath: /data
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: caustica-data
