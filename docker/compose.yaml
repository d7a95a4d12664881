# mountopt on PostgreSQL: postgres, a one-shot migrate step, the API and two workers.
#   docker compose -f docker/compose.yaml up --build
#   docker compose -f docker/compose.yaml up --scale worker=4   # more workers
# The API listens on http://127.0.0.1:8000 (docs at /docs).
name: mountopt

x-mountopt: &mountopt
  build:
    context: ..
    dockerfile: docker/Dockerfile
  image: mountopt:latest
  environment: &environment
    DATABASE_URL: postgresql+psycopg://mountopt:${POSTGRES_PASSWORD:-mountopt}@postgres:5432/mountopt
    MOUNTOPT_HEARTBEAT_INTERVAL_S: "5"
    MOUNTOPT_STALE_TIMEOUT_S: "60"
    MOUNTOPT_MAX_QUEUED_PER_OWNER: "20"
  restart: unless-stopped

services:
  postgres:
    image: postgres:16
    environment:
      POSTGRES_USER: mountopt
      POSTGRES_PASSWORD: ${POSTGRES_PASSWORD:-mountopt}
      POSTGRES_DB: mountopt
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U mountopt -d mountopt"]
      interval: 5s
      timeout: 3s
      retries: 20
    restart: unless-stopped

  migrate:
    <<: *mountopt
    command: ["mountopt", "db", "upgrade"]
    restart: "no"
    depends_on:
      postgres:
        condition: service_healthy

  api:
    <<: *mountopt
    command: ["mountopt", "serve", "--host", "0.0.0.0", "--port", "8000", "--no-worker", "--no-upgrade"]
    ports:
      - "127.0.0.1:8000:8000"
    depends_on:
      migrate:
        condition: service_completed_successfully

  worker:
    <<: *mountopt
    # Several workers on one host share its cores, one study each: one kernel thread per
    # worker. A single worker per host would drop NUMBA_NUM_THREADS and use every core.
    command: ["mountopt", "worker"]
    environment:
      <<: *environment
      NUMBA_NUM_THREADS: "1"
    deploy:
      replicas: 2
    stop_grace_period: 2m   # SIGTERM: the worker hands its study back after the current generation
    healthcheck:
      disable: true
    depends_on:
      migrate:
        condition: service_completed_successfully

volumes:
  pgdata:
