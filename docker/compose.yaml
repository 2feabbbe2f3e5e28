# SniffPath with PostgreSQL: `POSTGRES_PASSWORD=... SNIFFPATH_API_TOKENS=<admin-token>:admin docker compose -f docker/compose.yaml up -d`
# Both variables are required (compose refuses to start without them; no default secrets).
# The password goes into a URL: use URL-safe characters (e.g. `openssl rand -hex 24`).
# The app listens on 127.0.0.1:8000 of the host; put a TLS reverse proxy in front (docs/hardening.md).
name: sniffpath

services:
  db:
    image: postgres:15
    environment:
      POSTGRES_DB: sniffpath
      POSTGRES_USER: sniffpath
      POSTGRES_PASSWORD: ${POSTGRES_PASSWORD:?set POSTGRES_PASSWORD}
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U sniffpath -d sniffpath"]
      interval: 5s
      timeout: 3s
      retries: 20
    restart: unless-stopped

  app:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    depends_on:
      db:
        condition: service_healthy
    environment:
      SNIFFPATH_ENVIRONMENT: production
      SNIFFPATH_DATABASE_URL: postgresql+psycopg://sniffpath:${POSTGRES_PASSWORD:?set POSTGRES_PASSWORD}@db:5432/sniffpath
      SNIFFPATH_API_TOKENS: ${SNIFFPATH_API_TOKENS:?set SNIFFPATH_API_TOKENS to a bootstrap admin token, TOKEN:admin}
      SNIFFPATH_HOST: 0.0.0.0
      SNIFFPATH_PORT: "8000"
      SNIFFPATH_VIEWER_HOST: 127.0.0.1
    ports:
      - "127.0.0.1:8000:8000"
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/api/health', timeout=4)"]
      interval: 10s
      timeout: 5s
      start_period: 30s
      retries: 3
    restart: unless-stopped

volumes:
  pgdata:
