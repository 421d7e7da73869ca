# roadest-can gateway image. Build from the repository root:
#   podman build -f docker/Dockerfile -t roadest-can .      (or: docker build ...)
# Behind a TLS-intercepting proxy, hand pip the proxy's CA (and an index mirror if you use one):
#   --build-arg PIP_CERT=/run/build-ca/ca.crt -v /etc/ssl/certs/ca-certificates.crt:/run/build-ca/ca.crt:ro
# Runs `roadest-can gateway` as an unprivileged user; the CAN interface comes from the host
# (network_mode: host, see docker/compose.yaml).
# Stage 1 builds the wheel, with the hot path compiled by mypyc (needs gcc and the Python
# headers); stage 2 installs it without any compiler.
FROM debian:bookworm-slim AS build

ARG PIP_CERT=
ARG PIP_INDEX_URL=

RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
      python3 python3-venv python3-dev gcc libc6-dev ca-certificates \
 && apt-get clean && rm -rf /var/lib/apt/lists/*

COPY pyproject.toml setup.py mypyc.ini README.md MANIFEST.in /src/
COPY roadest_can /src/roadest_can
# the wheel carries them as package resources (roadest_can/data/, copied by setup.py)
COPY dbc /src/dbc
COPY configs /src/configs
RUN python3 -m venv /opt/build \
 && ROADEST_CAN_COMPILE=1 /opt/build/bin/pip wheel --no-cache-dir --no-deps \
      ${PIP_CERT:+--cert "$PIP_CERT"} ${PIP_INDEX_URL:+--index-url "$PIP_INDEX_URL"} \
      --wheel-dir /wheels /src

FROM debian:bookworm-slim

ARG PIP_CERT=
ARG PIP_INDEX_URL=

# python3-venv brings ensurepip, ca-certificates lets pip verify PyPI.
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
      python3 python3-venv ca-certificates \
 && apt-get clean && rm -rf /var/lib/apt/lists/*

# The runtime only (no extras): python-can, cantools, numpy, pyyaml, crccheck.
COPY --from=build /wheels /wheels
RUN python3 -m venv /opt/roadest-can \
 && /opt/roadest-can/bin/pip install --no-cache-dir \
      ${PIP_CERT:+--cert "$PIP_CERT"} ${PIP_INDEX_URL:+--index-url "$PIP_INDEX_URL"} /wheels/*.whl \
 && /opt/roadest-can/bin/pip uninstall -y -q pip setuptools \
 && rm -rf /wheels

# The data files (DBC, vehicle parameters, scenarios) are in the wheel; the default config is
# copied from there.
RUN useradd --system --uid 10001 --user-group --no-create-home --home-dir /var/lib/roadest-can \
      --shell /usr/sbin/nologin roadest \
 && install -d -m 0755 /etc/roadest-can \
 && cp "$(/opt/roadest-can/bin/python -c 'from roadest_can import resources; print(resources.config_path("gateway.yaml"))')" \
      /etc/roadest-can/gateway.yaml \
 && install -d -m 0700 -o roadest -g roadest /var/lib/roadest-can

# STATE_DIRECTORY as systemd would set it: theta state and the status file read by `health`.
ENV PATH=/opt/roadest-can/bin:/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin \
    STATE_DIRECTORY=/var/lib/roadest-can \
    PYTHONUNBUFFERED=1 \
    OPENBLAS_NUM_THREADS=1 \
    OMP_NUM_THREADS=1
VOLUME /var/lib/roadest-can
USER roadest:roadest
WORKDIR /var/lib/roadest-can

# Healthy only while the gateway loop keeps rewriting its status file and says "running".
HEALTHCHECK --interval=15s --timeout=5s --start-period=20s --retries=3 \
  CMD ["roadest-can", "health", "--max-age", "10"]

ENTRYPOINT ["roadest-can", "gateway"]
CMD ["--config", "/etc/roadest-can/gateway.yaml"]
