#!/usr/bin/env bash
# Installs what the build needs and is missing: Debian packages through
# apt-get (sudo when not root), Python packages into .venv. Quiet and quick
# when everything is there already.
set -euo pipefail
cd "$(dirname "$0")/.."

# libc6-dev: the C library's headers for the native builds (gcc only
# recommends it).
DEB_PACKAGES=(gcc libc6-dev make gcc-avr avr-libc binutils-avr avrdude simavr
              libsimavr-dev libelf-dev libcmocka-dev clang libclang-rt-14-dev
              pkg-config
              arduino-core-avr)

missing=()
for pkg in "${DEB_PACKAGES[@]}"; do
    status=$(dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null || true)
    [[ "$status" == "install ok installed" ]] || missing+=("$pkg")
done
# .venv is made by the python3 on PATH. None at all: Debian's (python3 is
# only a recommendation of other packages). One without venv/ensurepip
# (Debian's own, bare) needs python3-venv.
if ! command -v python3 >/dev/null; then
    missing+=(python3 python3-venv)
elif ! python3 -c 'import venv, ensurepip' 2>/dev/null; then
    missing+=(python3-venv)
fi
if ((${#missing[@]})); then
    echo "ensure-deps: installing Debian packages: ${missing[*]}"
    sudo=""
    if [[ $(id -u) -ne 0 ]]; then sudo="sudo"; fi
    export DEBIAN_FRONTEND=noninteractive
    $sudo apt-get update -qq
    $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

VENV=.venv
STAMP=$VENV/.moonloop-installed
PY_SPEC=(host/pyproject.toml host/constraints.txt)
if [[ ! -x $VENV/bin/python ]]; then
    echo "ensure-deps: creating $VENV"
    python3 -m venv "$VENV"
fi
# The stamp holds the checksums of the ranges and the pins it was installed
# from: a change to either file (or a checkout that resets mtimes) reinstalls.
want=$(sha256sum "${PY_SPEC[@]}")
if [[ ! -f $STAMP || "$(cat "$STAMP")" != "$want" ]]; then
    echo "ensure-deps: installing Python packages into $VENV (${PY_SPEC[*]})"
    log=$VENV/pip-install.log
    pip=("$VENV/bin/python" -m pip install -q -c host/constraints.txt)
    if ! { "${pip[@]}" --upgrade pip && "${pip[@]}" -e "host[test]"; } >"$log" 2>&1; then
        cat "$log" >&2
        echo "ensure-deps: pip install failed (log: $log)" >&2
        exit 1
    fi
    echo "$want" > "$STAMP"
fi
