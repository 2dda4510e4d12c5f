# One image for every service of the cluster: ray-head, ray-worker, coordinator, api.
FROM python:3.11-slim

ENV PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    RAY_USAGE_STATS_ENABLED=0 \
    NUMBA_CACHE_DIR=/tmp/numba-cache

RUN apt-get update && apt-get install -y --no-install-recommends curl && rm -rf /var/lib/apt/lists/*

WORKDIR /app
COPY pyproject.toml README.md ./
COPY worker ./worker
COPY services ./services
COPY storage ./storage
COPY api ./api
RUN pip install .
# numba's kernels compiled once, into the image: without them every container's first task compiles them again
# (minutes on a small machine). In /app, whose sources Ray's workers import (their working folder is the
# driver's); a CPU other than the build machine's misses this cache and compiles into the same folder.
RUN python -c "from services.run.cluster_check import probe; probe(50)" && chmod -R a+rwX /tmp/numba-cache

RUN useradd --create-home --uid 1000 swarmevo && mkdir -p /data && chown swarmevo /data
USER swarmevo
EXPOSE 8000
CMD ["swarmevo", "serve", "--host", "0.0.0.0"]
