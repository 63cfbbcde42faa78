# A container image with gonio's three binaries, built on Debian 12 (the project's platform).
#   docker build -f deploy/Dockerfile -t gonio .
# (from the repository's top folder; deploy/Dockerfile.dockerignore keeps build trees out).
# The Kubernetes manifests in deploy/kubernetes run it as `gonio-coordinator` and `gonio-worker`.

FROM debian:12 AS build
COPY deploy/install-deps.sh /src/deploy/install-deps.sh
RUN /src/deploy/install-deps.sh && rm -rf /var/lib/apt/lists/*
COPY . /src
RUN cmake -S /src -B /build -DCMAKE_BUILD_TYPE=Release -DBUILD_TESTING=OFF \
 && cmake --build /build -j"$(nproc)" --target gonio gonio-coordinator gonio-worker \
 && mkdir -p /out/bin \
 && cp /build/bin/gonio /build/bin/gonio-coordinator /build/bin/gonio-worker /out/bin/ \
 && strip /out/bin/* \
 # The Debian packages that own the shared libraries the binaries load: the runtime stage
 # installs exactly those, so the list cannot drift from the build.
 # (ldd may name /lib/... where dpkg knows /usr/lib/..., hence the three tries).
 && ldd /out/bin/* | awk '/=> \// {print $3}' | sort -u | while read -r f; do \
      dpkg -S "$f" 2>/dev/null || dpkg -S "$(readlink -f "$f")" 2>/dev/null \
        || dpkg -S "/usr$f"; \
    done | cut -d: -f1 | sort -u > /out/runtime-packages

FROM debian:12-slim
COPY --from=build /out/runtime-packages /tmp/runtime-packages
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
      $(cat /tmp/runtime-packages) ca-certificates \
 && rm -rf /var/lib/apt/lists/* /tmp/runtime-packages \
 && groupadd --system --gid 999 gonio \
 && useradd --system --uid 999 --gid gonio --home-dir /var/lib/gonio --create-home \
      --shell /usr/sbin/nologin gonio
COPY --from=build /out/bin/ /usr/local/bin/
USER gonio
WORKDIR /var/lib/gonio
VOLUME /var/lib/gonio
EXPOSE 50051
# SIGTERM is the graceful stop for both daemons (drain / hand the task back, exit 0).
STOPSIGNAL SIGTERM
# TLS with tokens: mount the certificate, key and tokens file at /etc/gonio (README, "TLS and
# tokens"); the Kubernetes recipe passes its own arguments from a Secret.
CMD ["gonio-coordinator", "--listen", "0.0.0.0:50051", "--data-dir", "/var/lib/gonio", \
     "--tls-cert", "/etc/gonio/server.pem", "--tls-key", "/etc/gonio/server.key", \
     "--tokens", "/etc/gonio/tokens"]
