#!/bin/sh
# Start SniffPath the same way in the container and without it (CI runs this file):
# check the settings, migrate the database to the newest revision, add the seed
# catalogue (idempotent, never overwrites edits), then serve the app with uvicorn.
# Settings come from SNIFFPATH_* variables (docs/settings.md); `sniffpath` and
# `uvicorn` must be on PATH (the image installs them; in a checkout: .venv/bin).
set -eu

sniffpath settings --check
sniffpath db upgrade
if [ "${SNIFFPATH_SEED:-1}" = "1" ]; then
  sniffpath db seed
fi

# exec: uvicorn becomes this process, so `docker stop` (SIGTERM) reaches it directly.
exec uvicorn --factory server.app:create_app \
  --host "${SNIFFPATH_HOST:-127.0.0.1}" \
  --port "${SNIFFPATH_PORT:-8000}" \
  --no-server-header \
  --timeout-graceful-shutdown 20 \
  --log-level "${SNIFFPATH_LOG_LEVEL:-info}"
