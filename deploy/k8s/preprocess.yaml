# Optional: build the photon maps / irradiance cache once (run it before
# render-parts.yaml and set PREPROCESS there). Same SCENE, seed and
# integrator flags as the parts.
apiVersion: batch/v1
kind: Job
metadata:
  name: caustica-preprocess
spec:
  backoffLimit: 1
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: preprocess
          image: caustica:latest
          command: ["/bin/sh", "-c"]
          args:
            - >-
              mkdir -p /data/$RUN &&
              caustica render $SCENE --spp 1 $ARGS
              --save-preprocess /data/$RUN/preprocess.bin
              -o /data/$RUN/preprocess-check.exr
          env:
            - name: SCENE
              value: /opt/caustica/scenes/cornell-box.xml
            - name: RUN
              value: cornell-1024
            - name: ARGS
              value: "--integrator photonmapper --threads 4"
          volumeMounts:
            - name: data
              mountPath: /data
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: caustica-data
