#!/usr/bin/env bash
# The test suite on the NEWEST versions pip resolves today (not the lock): run it before updating
# requirements/lock.txt, and now and then to see upstream breakage before users do. Not part of CI.
#
#   bash benchmarks/newest.sh [VENV_DIR] [pytest args...]     (default venv: /tmp/fricctl-newest)
#
# It prints the resolved versions next to the lock's, then runs pytest with its arguments. To adopt the
# versions as the new lock after a green run:  VENV_DIR/bin/pip freeze | grep -v '^fricctl' (keep the header).
set -euo pipefail
cd "$(dirname "$0")/.."
venv="${1:-/tmp/fricctl-newest}"
shift || true
rm -rf "$venv"
python3 -m venv "$venv"
"$venv/bin/pip" install -q --upgrade --upgrade-strategy eager '.[test]'
echo "resolved (newest) vs requirements/lock.txt:"
"$venv/bin/pip" freeze | grep -v '^fricctl' | while IFS= read -r line; do
  name="${line%%==*}"
  locked="$(grep -i "^${name}==" requirements/lock.txt || true)"
  if [ "$line" != "$locked" ]; then echo "  $line   (lock: ${locked:-absent})"; fi
done
"$venv/bin/python" -m pytest -q "$@"
