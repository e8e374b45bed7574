#!/usr/bin/env bash
# What `make test` needs from the system (README, Quick start), checked before anything is
# installed: prints the missing Debian/Ubuntu packages in one line and exits 1, else prints
# nothing. MIMICLAB_TEST_PG / MIMICLAB_TEST_REDIS naming servers make their binaries optional.
# With --packages it prints only the missing packages' names (for .ci/run to install them).
set -uo pipefail
cd "$(dirname "$0")/.."

missing=()
need() { missing+=("$1"); }
have() { command -v "$1" >/dev/null 2>&1; }
has_lib() { { ldconfig -p 2>/dev/null || /sbin/ldconfig -p 2>/dev/null; } | grep -q "[[:space:]]$1 "; }

python=${PYTHON:-python3.11}
if [ ! -x .venv/bin/python ]; then  # the venv is made once, from this interpreter
  have "$python" || need "$python"
  "$python" -c 'import ensurepip, venv' >/dev/null 2>&1 || need "$python-venv"
fi

# Vite 7 builds the dashboard: Node 20.19 or newer
if ! have node || ! node -e 'const [a, b] = process.versions.node.split(".").map(Number);
    process.exit(a > 20 || (a === 20 && b >= 19) ? 0 : 1)'; then
  need "nodejs(>=20.19)"
fi
have npm || need npm

# the tests' own PostgreSQL and Redis (backend/throwaway_servers.py)
if [ -z "${MIMICLAB_TEST_PG:-}" ]; then
  if have initdb; then pg_bin=$(dirname "$(readlink -f "$(command -v initdb)")")
  else pg_bin=$(ls -d /usr/lib/postgresql/*/bin 2>/dev/null | sort -V | tail -n 1); fi
  [ -n "$pg_bin" ] && [ -x "$pg_bin/initdb" ] && [ -x "$pg_bin/postgres" ] || need postgresql
  # as root the server runs as `postgres`, the user Debian's package makes
  [ "$(id -u)" != 0 ] || id postgres >/dev/null 2>&1 || need "postgresql(user postgres)"
fi
[ -n "${MIMICLAB_TEST_REDIS:-}" ] || have redis-server || need redis-server

# the dashboard's browser tests drive Debian's Chromium; the compose file is validated offline
have chromium || have chromium-browser || need chromium
have docker-compose || need docker-compose

# MuJoCo's offscreen renderer: EGL (tests/conftest.py's default) with a driver, or OSMesa
if [ "${MUJOCO_GL:-egl}" = osmesa ]; then
  has_lib libOSMesa.so.8 || has_lib libOSMesa.so.6 || need libosmesa6
else
  has_lib libEGL.so.1 || need libegl1
  # without a GPU's vendor library, Mesa's software driver
  has_lib libEGL_nvidia.so.0 || compgen -G "/usr/lib*/*dri/swrast_dri.so" >/dev/null \
    || compgen -G "/usr/lib*/*/dri/swrast_dri.so" >/dev/null || need libgl1-mesa-dri
fi

packages="${missing[*]//(*)/}"
if [ "${1:-}" = --packages ]; then
  echo "$packages"
elif [ ${#missing[@]} -gt 0 ]; then
  echo "missing: ${missing[*]} — apt-get install $packages (README, Quick start)" >&2
fi
[ ${#missing[@]} -eq 0 ]
