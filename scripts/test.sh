#!/usr/bin/env bash
# Runs every test of omnisim, installing first whatever a fresh machine lacks.
# This is the README's test command; .ci/run calls it.
set -euo pipefail
cd "$(dirname "$0")/.."

# Debian packages, as root or through sudo.
apt_install() {
  local sudo=""
  if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq "$@"
}

# rustfmt and clippy come with rustup's default profile; a minimal toolchain lacks them.
if command -v rustup >/dev/null 2>&1; then
  cargo fmt --version >/dev/null 2>&1 || rustup component add rustfmt
  cargo clippy --version >/dev/null 2>&1 || rustup component add clippy
fi

cargo fmt --all -- --check
cargo clippy --workspace --all-targets --locked -- -D warnings

# A throwaway PostgreSQL cluster for the tests (issue 18): installed from Debian's
# packages when missing, started as an unprivileged user when root, removed at exit.
pg_dir=$(mktemp -d)
trap 'scripts/pg-test-cluster.sh stop "$pg_dir"' EXIT
OMNISIM_TEST_PG=$(scripts/pg-test-cluster.sh start "$pg_dir")
export OMNISIM_TEST_PG

if cargo nextest --version >/dev/null 2>&1; then
  # `--run-ignored all`: the tests that need the PostgreSQL cluster started above are
  # `#[ignore]`d without it (tests/service/instances.rs), so that a bare `cargo test` says so.
  # The integration tests are two binaries (issue 28 item 7): `physics` (no server) and
  # `service` (the real server: the `api_*` modules, the command line, instances).
  cargo nextest run --workspace --all-targets --locked --no-fail-fast --run-ignored all
  # The API tests again, every test server on a database of its own on PostgreSQL.
  OMNISIM_TEST_STORE=postgres cargo nextest run --locked --no-fail-fast -E 'binary(service) & test(/^api_/) & !test(/::sqlite_only_/)'
else
  cargo test --workspace --all-targets --locked --no-fail-fast -- --include-ignored
  OMNISIM_TEST_STORE=postgres cargo test --locked --no-fail-fast --test service -- api_ --skip ::sqlite_only_
fi
# Doc tests are not run by nextest.
cargo test --workspace --doc --locked

# The dashboard's tests: unit tests of its JavaScript, and end-to-end tests in Debian's
# headless Chromium (driven by playwright-core from npm) against the real binary.
# Node.js 20 or later (playwright-core's floor; Debian 13's nodejs package is 20).
if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then
  apt_install nodejs npm
fi
if [ "$(node -p 'process.versions.node.split(".")[0]')" -lt 20 ]; then
  echo "the browser tests need Node.js >= 20; this is $(node --version)" >&2
  exit 1
fi
if [ -z "${CHROMIUM_PATH:-}" ] && ! command -v chromium >/dev/null 2>&1; then
  apt_install chromium
fi
(cd tests/browser && npm ci --no-audit --no-fund --loglevel=error)
cargo build --locked --bin omnisim
# The binary the tests start, wherever CARGO_TARGET_DIR puts it.
target_dir=$(cargo metadata --format-version 1 --no-deps --locked |
  node -e 'let s = ""; process.stdin.on("data", (d) => { s += d; }).on("end", () => console.log(JSON.parse(s).target_directory));')
export OMNISIM_BIN="${OMNISIM_BIN:-$target_dir/debug/omnisim}"
export OMNISIM_TEST_OUT="${OMNISIM_TEST_OUT:-$target_dir/browser-tests}"
(cd tests/browser && node --test --test-concurrency=1 unit/ e2e/)
echo "browser screenshots and timings: $OMNISIM_TEST_OUT/"

# The Python client's tests (clients/python, issue 32) against the same binary, through its
# pytest fixture, on the machine's Python 3 in a virtual environment of their own.
if ! python3 -c 'import venv, ensurepip' >/dev/null 2>&1; then
  apt_install python3-venv
fi
python3 -m venv "$target_dir/pyenv" && "$target_dir/pyenv/bin/pip" install -q "./clients/python[test,pandas]" &&
  OMNISIM_BIN="$OMNISIM_BIN" "$target_dir/pyenv/bin/python" -m pytest -q clients/python/tests
