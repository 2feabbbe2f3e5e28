# SniffPath server image: python:3.11-slim, a non-root user, uvicorn via docker/start.sh.
# Build from the repository root: docker build -f docker/Dockerfile .  (compose does this)
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1

# pg_dump / pg_restore for `sniffpath db backup|restore` against PostgreSQL.
RUN apt-get update \
 && apt-get install -y --no-install-recommends postgresql-client \
 && rm -rf /var/lib/apt/lists/*

WORKDIR /app
COPY pyproject.toml README.md ./
COPY sniffpath ./sniffpath
COPY rules ./rules
COPY simulator ./simulator
COPY planner ./planner
COPY db ./db
COPY server ./server
COPY web ./web
COPY examples ./examples
COPY docker/start.sh ./docker/start.sh
# The planner has two C extensions (planner/_tour_search.c, planner/_clearance.c): the compiler is there for the build only.
RUN apt-get update \
 && apt-get install -y --no-install-recommends gcc libc6-dev \
 && pip install . \
 && apt-get purge -y --auto-remove gcc libc6-dev \
 && rm -rf /var/lib/apt/lists/* \
 && chmod 0755 /app/docker/start.sh

# Run as an unprivileged user; /data holds a SQLite database when no PostgreSQL is given.
RUN useradd --create-home --uid 10001 --shell /usr/sbin/nologin sniffpath \
 && mkdir /data && chown sniffpath:sniffpath /data
USER sniffpath
WORKDIR /data

ENV SNIFFPATH_HOST=0.0.0.0 \
    SNIFFPATH_PORT=8000 \
    SNIFFPATH_DATABASE_URL=sqlite:////data/sniffpath.db
EXPOSE 8000

HEALTHCHECK --interval=10s --timeout=5s --start-period=30s --retries=3 \
  CMD ["python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/api/health', timeout=4)"]

ENTRYPOINT ["/app/docker/start.sh"]
