# MimicLab service image: the API (`mimiclab serve --no-worker`) and workers (`mimiclab worker`).
# A CPU-only torch keeps the image small: pass its package index as TORCH_INDEX_URL.

FROM node:20-bookworm-slim AS dashboard
WORKDIR /src/frontend
COPY frontend/package.json frontend/package-lock.json ./
RUN npm ci --no-audit --no-fund
COPY frontend/ ./
RUN npm run build

FROM python:3.11-slim-bookworm
ARG TORCH_INDEX_URL=""
# EGL and OSMesa for MuJoCo's offscreen renderer (clips are rendered headless)
RUN apt-get update \
    && apt-get install -y --no-install-recommends libegl1 libgl1 libosmesa6 \
    && rm -rf /var/lib/apt/lists/*
RUN useradd --create-home --uid 1000 mimiclab && mkdir /data && chown mimiclab /data
ENV PYTHONUNBUFFERED=1 MUJOCO_GL=egl MIMICLAB_HOME=/data
WORKDIR /app
COPY pyproject.toml README.md ./
COPY mimic ./mimic
COPY backend ./backend
COPY worker ./worker
COPY motions ./motions
COPY configs ./configs
COPY policies ./policies
RUN if [ -n "$TORCH_INDEX_URL" ]; then \
        pip install --no-cache-dir --index-url "$TORCH_INDEX_URL" torch==2.13.0; \
    fi \
    && pip install --no-cache-dir -e .
COPY --from=dashboard /src/frontend/dist ./frontend/dist
USER mimiclab
EXPOSE 8000
HEALTHCHECK --interval=15s --timeout=5s --retries=5 \
    CMD python -c "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/api/health', timeout=4)"
CMD ["mimiclab", "serve", "--no-worker", "--host", "0.0.0.0"]
