#!/usr/bin/env bash
# Regenerate requirements/lock.txt: the newest versions pyproject.toml's ranges allow today, resolved in
# a new virtual environment, with the dev extras. Run from anywhere; then run the suite and commit.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
env=$(mktemp -d -t neurojax-lock.XXXXXX)
trap 'rm -rf "$env"' EXIT
python3 -m venv "$env"
"$env/bin/python" -m pip install -q --upgrade pip
"$env/bin/python" -m pip install -q -e "$root[dev]"
{ echo "# Known-good versions for neurojax (CI installs with these as constraints)."
  echo "# Made by requirements/make-lock.sh with $("$env/bin/python" --version) on $(uname -sm)."
  "$env/bin/python" -m pip freeze --exclude-editable | grep -v -i '^neurojax'; } > "$root/requirements/lock.txt"
echo "wrote $root/requirements/lock.txt"
