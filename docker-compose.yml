# A swarmevo cluster: a Ray head, scalable Ray workers, one coordinator and the api.
#   export RAY_AUTH_TOKEN=$(python3 -c "import secrets; print(secrets.token_hex(32))")
#   export SWARMEVO_API_TOKEN=$(python3 -c "import secrets; print(secrets.token_urlsafe(32))")
#   docker compose up --scale ray-worker=4
# Every Ray node and the coordinator (a Ray driver) share RAY_AUTH_TOKEN: Ray refuses a node or a
# driver without the cluster's token.
# Ray's ports stay on the compose network (nothing is published but the api); the SQLite file and the
# artefacts live on one named volume shared by the coordinator and the api.
# On PostgreSQL (docs/deployment.md: PostgreSQL), with a second api replica and a second coordinator that takes over a
# run whose coordinator died:
#   export POSTGRES_PASSWORD=$(python3 -c "import secrets; print(secrets.token_urlsafe(24))")
#   export SWARMEVO_DATABASE_URL=postgresql://swarmevo:$POSTGRES_PASSWORD@postgres:5432/swarmevo
#   docker compose --profile postgres up
# tests/e2e/test_cluster.py starts these same commands as plain processes on loopback.

x-swarmevo: &swarmevo
  build: .
  image: swarmevo:latest
  environment: &env
    RAY_USAGE_STATS_ENABLED: "0"
    SWARMEVO_DATABASE_URL: ${SWARMEVO_DATABASE_URL:-sqlite:////data/swarmevo.db}
    SWARMEVO_ARTEFACT_DIR: /data/artefacts

x-ray-token: &ray_token "${RAY_AUTH_TOKEN:?set RAY_AUTH_TOKEN, the Ray cluster's shared token: export RAY_AUTH_TOKEN=$(python3 -c 'import secrets; print(secrets.token_hex(32))')}"

services:
  ray-head:
    <<: *swarmevo
    environment:
      <<: *env
      RAY_AUTH_TOKEN: *ray_token
    command: ray start --head --node-ip-address=ray-head --port=6379 --num-cpus=1 --include-dashboard=false --disable-usage-stats --block
    shm_size: 2gb
    healthcheck:
      test: ["CMD", "ray", "status", "--address=ray-head:6379"]
      interval: 10s
      timeout: 10s
      retries: 12

  ray-worker:
    <<: *swarmevo
    environment:
      <<: *env
      RAY_AUTH_TOKEN: *ray_token
    command: ray start --address=ray-head:6379 --disable-usage-stats --block
    shm_size: 2gb
    depends_on:
      ray-head:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "ray", "status", "--address=ray-head:6379"]
      interval: 10s
      timeout: 10s
      retries: 12

  coordinator: &coordinator
    <<: *swarmevo
    restart: on-failure  # on PostgreSQL it may start before the server answers
    # A Ray driver needs a Ray node on its own machine: the coordinator joins as one with no CPUs, so that
    # no evaluation runs beside it, and then attaches to it.
    command: sh -c "ray start --address=ray-head:6379 --num-cpus=0 --disable-usage-stats && exec swarmevo coordinator"
    shm_size: 1gb
    environment:
      <<: *env
      RAY_ADDRESS: ray-head:6379
      RAY_AUTH_TOKEN: *ray_token
    volumes:
      - swarmevo-data:/data
    depends_on:
      ray-head:
        condition: service_healthy
      api:
        condition: service_healthy
    healthcheck:
      # the coordinator writes a heartbeat on every run it holds; liveness is its process
      test: ["CMD-SHELL", "pgrep -f 'swarmevo coordinator' >/dev/null"]
      interval: 15s
      timeout: 5s
      retries: 3

  api: &api
    <<: *swarmevo
    restart: on-failure
    # the database comes from SWARMEVO_DATABASE_URL in the environment, never the command line: a password
    # in argv is anyone's to read (ps, docker inspect)
    command: swarmevo api --host 0.0.0.0 --port 8000
    environment:
      <<: *env
      SWARMEVO_API_TOKEN: "${SWARMEVO_API_TOKEN:?set SWARMEVO_API_TOKEN, the api refuses to listen beyond loopback without one}"
    ports:
      - "127.0.0.1:8000:8000"
    volumes:
      - swarmevo-data:/data
    healthcheck:
      test: ["CMD", "curl", "-fsS", "http://127.0.0.1:8000/api/v1/health"]
      interval: 10s
      timeout: 5s
      retries: 6

  # --- the profile `postgres`: the database server, a second api replica and a second coordinator -------------
  postgres:
    profiles: [postgres]
    build:
      context: .
      dockerfile: Dockerfile.postgres
    image: swarmevo-postgres:latest
    environment:
      POSTGRES_PASSWORD: ${POSTGRES_PASSWORD:-}  # its entrypoint refuses to make a cluster without one
    volumes:
      - swarmevo-postgres:/var/lib/postgresql/data

  api-2:
    <<: *api
    profiles: [postgres]
    ports:
      - "127.0.0.1:8001:8000"
    depends_on:
      postgres:
        condition: service_healthy

  coordinator-2:
    <<: *coordinator
    profiles: [postgres]
    depends_on:
      ray-head:
        condition: service_healthy
      postgres:
        condition: service_healthy

volumes:
  swarmevo-data:
  swarmevo-postgres:
