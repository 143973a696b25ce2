# vopt-server on Kubernetes: one GPU per pod, gRPC health probes
# (Kubernetes >= 1.24), a bearer token from a Secret, a ClusterIP Service,
# Prometheus /metrics on port 9464 (plain HTTP, no auth: for the cluster
# network only; the prometheus.io/* annotations are the convention of
# Prometheus' kubernetes_sd example configs, not a Kubernetes API).
#
#   kubectl create secret generic vopt-token --from-literal=token="$(openssl rand -hex 24)"
#   kubectl apply -f deploy/kubernetes/vopt-server.yaml
apiVersion: apps/v1
kind: Deployment
metadata:
  name: vopt-server
  labels: {app: vopt-server}
spec:
  replicas: 1
  selector:
    matchLabels: {app: vopt-server}
  template:
    metadata:
      labels: {app: vopt-server}
      annotations:   # pod-level discovery (role: pod)
        prometheus.io/scrape: "true"
        prometheus.io/port: "9464"
        prometheus.io/path: /metrics
    spec:
      terminationGracePeriodSeconds: 45   # SIGTERM drains in-flight work first
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
      containers:
        - name: vopt-server
          image: vopt-server:latest
          args:
            - --listen=0.0.0.0:50051
            - --engine=cuda
            - --max-volume-bytes=8G
            - --max-scenes=16
            - --max-concurrent-queries=32
            - --auth-token-file=/etc/vopt/token
            - --log-level=info
            - --metrics-listen=0.0.0.0:9464
          ports:
            - {name: grpc, containerPort: 50051}
            - {name: metrics, containerPort: 9464}
          resources:
            limits:
              nvidia.com/gpu: 1
              memory: 24Gi
            requests:
              cpu: "2"
              memory: 8Gi
          # grpc.health.v1 needs no token; NOT_SERVING while starting and draining.
          startupProbe:
            grpc: {port: 50051, service: vopt.v1.ViewOptimiser}
            periodSeconds: 2
            failureThreshold: 60
          readinessProbe:
            grpc: {port: 50051, service: vopt.v1.ViewOptimiser}
            periodSeconds: 5
          livenessProbe:
            grpc: {port: 50051}
            periodSeconds: 10
            failureThreshold: 3
          volumeMounts:
            - {name: token, mountPath: /etc/vopt, readOnly: true}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: [ALL]}
      volumes:
        - name: token
          secret:
            secretName: vopt-token
            items: [{key: token, path: token}]
---
apiVersion: v1
kind: Service
metadata:
  name: vopt-server
  labels: {app: vopt-server}
  annotations:   # endpoint discovery (role: endpoints)
    prometheus.io/scrape: "true"
    prometheus.io/port: "9464"
    prometheus.io/path: /metrics
spec:
  selector: {app: vopt-server}
  ports:
    - {name: grpc, port: 50051, targetPort: grpc, appProtocol: grpc}
    - {name: metrics, port: 9464, targetPort: metrics, appProtocol: http}
