# One machine: Ray head + 2 workers, an MLflow tracking server on PostgreSQL with a
# proxied artifact store, and volumes for datasets and runs. Every port binds 127.0.0.1.
#   docker build -f docker/Dockerfile -t rex:cpu .
#   docker compose -p rex -f docker/compose.yaml up -d
#   docker compose -p rex -f docker/compose.yaml exec ray-head ray job submit \
#     --address http://127.0.0.1:8265 --working-dir /opt/rex -- \
#     python jobs/make_dataset.py --config configs/data/tsptw20.yaml output=/data/tsptw20
# MLflow UI: http://127.0.0.1:5000   Ray dashboard: http://127.0.0.1:8265

x-rex: &rex
  image: ${REX_IMAGE:-rex:cpu}
  environment:
    MLFLOW_TRACKING_URI: http://mlflow:5000
  volumes:
    - data:/data
    - runs:/runs
  shm_size: 2gb

services:
  postgres:
    image: postgres:16.4-bookworm
    environment:
      POSTGRES_USER: mlflow
      POSTGRES_PASSWORD: ${MLFLOW_DB_PASSWORD:-mlflow}
      POSTGRES_DB: mlflow
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U mlflow -d mlflow"]
      interval: 5s
      timeout: 3s
      retries: 20

  mlflow:
    image: ${REX_IMAGE:-rex:cpu}
    command:
      - mlflow
      - server
      - --host=0.0.0.0
      - --port=5000
      - --workers=1
      - --backend-store-uri=postgresql://mlflow:${MLFLOW_DB_PASSWORD:-mlflow}@postgres:5432/mlflow
      - --artifacts-destination=/mlartifacts
    environment:
      MLFLOW_SERVER_ENABLE_JOB_EXECUTION: "false"
    volumes:
      - mlartifacts:/mlartifacts
    ports:
      - "127.0.0.1:5000:5000"
    depends_on:
      postgres:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "curl", "-fsS", "http://127.0.0.1:5000/health"]
      interval: 10s
      timeout: 5s
      retries: 30

  ray-head:
    <<: *rex
    command: ["ray", "start", "--head", "--port=6379", "--dashboard-host=0.0.0.0", "--block"]
    ports:
      - "127.0.0.1:8265:8265"
    depends_on:
      mlflow:
        condition: service_healthy

  ray-worker:
    <<: *rex
    command: ["ray", "start", "--address=ray-head:6379", "--block"]
    depends_on:
      - ray-head
    deploy:
      replicas: 2

volumes:
  data:
  runs:
  pgdata:
  mlartifacts:
