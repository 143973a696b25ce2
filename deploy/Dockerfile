# vopt-server in a container: built on the CUDA devel image, run on the CUDA
# runtime image as a non-root user.
#
#   docker build -f deploy/Dockerfile -t vopt-server .      (context: the repository root;
#   deploy/Dockerfile.dockerignore keeps build trees out of it)
#   docker run --gpus all -p 50051:50051 vopt-server
# Ubuntu 24.04: CMake >= 3.25 (the project's minimum), gRPC 1.51, protobuf 3.21.
ARG CUDA_VERSION=12.6.3
ARG UBUNTU=ubuntu24.04

FROM nvidia/cuda:${CUDA_VERSION}-devel-${UBUNTU} AS build
# The build packages are scripts/packages.txt, the list scripts/install_deps.sh
# installs too: one list, so the container and a developer's machine build alike.
COPY scripts/packages.txt /tmp/packages.txt
RUN apt-get update && sed -e 's/#.*//' -e '/^[[:space:]]*$/d' /tmp/packages.txt \
      | DEBIAN_FRONTEND=noninteractive xargs apt-get install -y --no-install-recommends \
    && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY . .
# Build for the GPUs the image will run on (never "native": no GPU at build time).
ARG CUDA_ARCHS=80;90
RUN cmake -S . -B /build -G Ninja -DCMAKE_BUILD_TYPE=Release -DVOPT_ENABLE_CUDA=ON \
      -DCMAKE_CUDA_ARCHITECTURES="${CUDA_ARCHS}" -DVOPT_BUILD_TESTS=OFF \
    && cmake --build /build --target vopt-server vopt \
    && mkdir -p /opt/vopt/bin \
    && cp /build/server/vopt-server /build/client/cli/vopt /opt/vopt/bin/

FROM nvidia/cuda:${CUDA_VERSION}-runtime-${UBUNTU}
RUN apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
      libgrpc++1.51t64 libgrpc29t64 libprotobuf32t64 libspdlog1.12 libfmt9 libpng16-16t64 zlib1g libbz2-1.0 \
      libcairo2 libprometheus-cpp-core1.0 libprometheus-cpp-pull1.0 fonts-dejavu-core ca-certificates \
    && rm -rf /var/lib/apt/lists/* \
    && groupadd --system --gid 10001 vopt \
    && useradd --system --uid 10001 --gid vopt --home-dir /var/lib/vopt --create-home --shell /usr/sbin/nologin vopt
COPY --from=build /opt/vopt/bin/ /usr/local/bin/
USER 10001:10001
WORKDIR /var/lib/vopt
EXPOSE 50051
# Prometheus /metrics when started with --metrics-listen 0.0.0.0:9464.
EXPOSE 9464
# Health: grpc.health.v1 on the same port (Kubernetes grpc probes, or
# grpc_health_probe). SIGTERM drains in-flight work, then stops.
# The default command serves the container's port open (--insecure-open:
# without it vopt-server refuses an address beyond loopback with no token
# or mutual TLS); only the port mapping decides who reaches it. Give
# --auth-token-file (a mounted secret) or TLS instead before exposing it.
STOPSIGNAL SIGTERM
ENTRYPOINT ["/usr/local/bin/vopt-server"]
CMD ["--listen", "0.0.0.0:50051", "--insecure-open", "--engine", "auto", "--max-volume-bytes", "8G", "--log-level", "info"]
