# The section service as a StatefulSet: each replica its own persistent volume (its sled cache), a headless
# Service that gives every pod a stable DNS name, and a ClusterIP Service for the ingress (docs/scale-out.md).
# The image is yours to build: any image with the `section-service` binary at /usr/local/bin (see
# docs/scale-out.md, "An image"); no image is published.
apiVersion: v1
kind: Service
metadata:
  name: vamflex-sections-headless
  labels:
    app.kubernetes.io/name: vamflex-section-service
spec:
  clusterIP: None
  selector:
    app.kubernetes.io/name: vamflex-section-service
  ports:
    - name: http
      port: 8720
      targetPort: http
---
apiVersion: v1
kind: Service
metadata:
  name: vamflex-sections
  labels:
    app.kubernetes.io/name: vamflex-section-service
spec:
  selector:
    app.kubernetes.io/name: vamflex-section-service
  ports:
    - name: http
      port: 8720
      targetPort: http
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: vamflex-section-service
spec:
  serviceName: vamflex-sections-headless
  replicas: 3
  podManagementPolicy: Parallel
  selector:
    matchLabels:
      app.kubernetes.io/name: vamflex-section-service
  template:
    metadata:
      labels:
        app.kubernetes.io/name: vamflex-section-service
    spec:
      terminationGracePeriodSeconds: 40
      containers:
        - name: section-service
          image: registry.example.org/vamflex/section-service:0.1.0
          args:
            - serve
            - --addr
            - 0.0.0.0:8720
            - --cache-dir
            - /var/lib/vamflex/cache
            - --token-file
            - /etc/vamflex/tokens
            - --log-format
            - json
            # SIGTERM: stop accepting, finish in-flight requests within this, flush the cache, exit 0
            - --drain-timeout-s
            - "30"
          ports:
            - name: http
              containerPort: 8720
          volumeMounts:
            - name: cache
              mountPath: /var/lib/vamflex
            - name: tokens
              mountPath: /etc/vamflex
              readOnly: true
          # /healthz needs no token (liveness); /metrics does
          livenessProbe:
            httpGet:
              path: /healthz
              port: http
            periodSeconds: 10
          readinessProbe:
            httpGet:
              path: /healthz
              port: http
            periodSeconds: 5
          resources:
            requests:
              cpu: "2"
              memory: 2Gi
            limits:
              memory: 8Gi
      volumes:
        - name: tokens
          secret:
            secretName: vamflex-tokens
  volumeClaimTemplates:
    - metadata:
        name: cache
      spec:
        accessModes:
          - ReadWriteOnce
        resources:
          requests:
            storage: 20Gi
---
# ingress-nginx in front of the replicas: consistent hashing on the section id header, so one section's
# requests reach one replica (the same rule as deploy/nginx/vamflex-sections.conf).
apiVersion: networking.k8s.io/v1
kind: Ingress
metadata:
  name: vamflex-sections
  annotations:
    nginx.ingress.kubernetes.io/upstream-hash-by: "$http_x_section_id"
    nginx.ingress.kubernetes.io/proxy-body-size: "256m"
    nginx.ingress.kubernetes.io/proxy-read-timeout: "300"
    nginx.ingress.kubernetes.io/proxy-request-buffering: "off"
    nginx.ingress.kubernetes.io/proxy-next-upstream: "error timeout non_idempotent"
spec:
  ingressClassName: nginx
  rules:
    - host: sections.example.org
      http:
        paths:
          - path: /
            pathType: Prefix
            backend:
              service:
                name: vamflex-sections
                port:
                  name: http
