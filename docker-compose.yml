# MimicLab on PostgreSQL and Redis: `POSTGRES_PASSWORD=... docker-compose up -d --scale worker=2`
# Then a token: `docker-compose run --rm api mimiclab token create --name me` (its last line).

x-service-env: &service-env
  DATABASE_URL: postgresql+psycopg://mimiclab:${POSTGRES_PASSWORD:?set POSTGRES_PASSWORD}@postgres:5432/mimiclab
  BROKER_URL: redis://redis:6379/0
  MIMICLAB_HOME: /data
  MIMICLAB_ALLOWED_HOSTS: '["localhost", "127.0.0.1", "api"]'

services:
  postgres:
    image: postgres:16
    environment:
      POSTGRES_USER: mimiclab
      POSTGRES_DB: mimiclab
      POSTGRES_PASSWORD: ${POSTGRES_PASSWORD:?set POSTGRES_PASSWORD}
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U mimiclab -d mimiclab"]
      interval: 5s
      timeout: 5s
      retries: 20
    restart: unless-stopped

  redis:
    image: redis:7
    # a broker must never evict a message; the append-only file survives restarts
    command: ["redis-server", "--appendonly", "yes", "--maxmemory-policy", "noeviction"]
    volumes:
      - redisdata:/data
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
      timeout: 5s
      retries: 20
    restart: unless-stopped

  prestart:
    build: .
    image: mimiclab:latest
    command: ["mimiclab", "migrate"]
    environment: *service-env
    depends_on:
      postgres:
        condition: service_healthy

  api:
    image: mimiclab:latest
    command: ["mimiclab", "serve", "--no-worker", "--host", "0.0.0.0", "--port", "8000"]
    environment: *service-env
    ports:
      - "127.0.0.1:${MIMICLAB_PORT:-8000}:8000"
    volumes:
      - runs:/data
    depends_on:
      prestart:
        condition: service_completed_successfully
      redis:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/api/health', timeout=4)"]
      interval: 15s
      timeout: 5s
      retries: 5
    restart: unless-stopped

  worker:
    image: mimiclab:latest
    command: ["mimiclab", "worker"]
    environment: *service-env
    volumes:
      - runs:/data
    # warm shutdown: running jobs checkpoint and are re-queued before the grace runs out
    stop_grace_period: 60s
    depends_on:
      prestart:
        condition: service_completed_successfully
      redis:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "python", "-c", "import os; os.kill(1, 0)"]
      interval: 30s
      timeout: 5s
      retries: 3
    restart: unless-stopped

  # Jobs with `device: cuda` wait in the gpu queue for this worker (`docker-compose --profile gpu
  # up -d`; needs the NVIDIA container toolkit). The image's torch is PyPI's CUDA build unless it
  # was built with a CPU-only TORCH_INDEX_URL.
  gpu-worker:
    image: mimiclab:latest
    profiles: ["gpu"]
    command: ["mimiclab", "worker", "--queues", "gpu"]
    environment: *service-env
    volumes:
      - runs:/data
    stop_grace_period: 60s
    deploy:
      resources:
        reservations:
          devices:
            - driver: nvidia
              count: 1
              capabilities: [gpu]
    depends_on:
      prestart:
        condition: service_completed_successfully
      redis:
        condition: service_healthy
    restart: unless-stopped

volumes:
  pgdata:
  redisdata:
  runs:
