#!/usr/bin/env bash
# Installs what this project needs and is missing; does nothing when all is there.
#   scripts/install-deps.sh sil     Debian packages for building and running the SIL
#   scripts/install-deps.sh test    ... plus everything the tests need
#   scripts/install-deps.sh spy     ... plus a JRE with AWT, for lcm-spy's window (make spy)
#   scripts/install-deps.sh venv [DIR]  the project's Python venv (DIR, default .venv) with pinned packages
# Debian packages need root (or sudo); 'apt-get update' runs once, only if something is missing.
set -euo pipefail
top=$(cd "$(dirname "$0")/.." && pwd -P)  # physical: the same tree by any path is one venv stamp

pkgs_sil=(build-essential pkg-config libglib2.0-dev liblcm-dev liblcm-bin python3-venv)
pkgs_test=("${pkgs_sil[@]}" libcmocka-dev liblcm-java libjchart2d-java default-jdk-headless
           gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm
           clang libclang-rt-14-dev valgrind iproute2 procps)
# make spy: lcm-spy's window needs a JRE with AWT (the headless JDK has none)
pkgs_spy=("${pkgs_test[@]}" default-jre)

missing_pkgs() {
    missing=()
    for p in "$@"; do
        dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
    done
}

need_pkgs() {
    local missing
    missing_pkgs "$@"
    [ ${#missing[@]} -eq 0 ] && return 0
    # one install at a time (make -j runs the sil and test installs side by side,
    # and apt-get fails on the other's dpkg lock): wait, then look again; if
    # the lock file cannot be made (build/ not ours), apt's own lock wait below
    # (the braces: a bare `exec 9>F 2>/dev/null` would send the rest of the script's stderr to /dev/null)
    if mkdir -p "$top/build" 2>/dev/null && { exec 9>"$top/build/.deps.lock"; } 2>/dev/null; then
        flock 9
        missing_pkgs "$@"
        [ ${#missing[@]} -eq 0 ] && return 0
    fi
    echo "install-deps: installing missing Debian packages: ${missing[*]}" >&2
    local sudo=()
    if [ "$(id -u)" -ne 0 ]; then
        command -v sudo >/dev/null || { echo "install-deps: need root or sudo to install: ${missing[*]}" >&2; exit 1; }
        sudo=(sudo)
    fi
    export DEBIAN_FRONTEND=noninteractive
    # DPkg::Lock::Timeout: wait for another apt (another checkout, unattended upgrades) instead of failing
    "${sudo[@]}" apt-get -o DPkg::Lock::Timeout=600 update -q </dev/null
    "${sudo[@]}" apt-get -o DPkg::Lock::Timeout=600 install -y -q --no-install-recommends "${missing[@]}" </dev/null
}

make_venv() {
    # the venv make uses (its VENV=; relative to the tree), by default the tree's .venv
    local venv="${1:-.venv}" req="$top/tools/requirements.txt"
    case "$venv" in /*) ;; *) venv="$top/$venv" ;; esac
    local stamp="$venv/.requirements.sha"
    local want
    # the venv's own path is in the stamp: a venv has absolute paths (scripts'
    # shebangs, the editable install), so a moved or copied tree makes a new one
    want=$({ cat "$req" "$top/tools/pyproject.toml"; echo "$venv"; } | sha256sum | cut -d' ' -f1)
    if [ -x "$venv/bin/python" ] && [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then
        return 0
    fi
    # a venv VENV= names (not this tree's .venv) may be another tree's: made here only where
    # there is none yet, never cleared (--clear would rebuild that tree's around this one)
    if [ "$venv" != "$top/.venv" ] && [ -e "$venv" ] && [ -n "$(ls -A "$venv" 2>/dev/null)" ]; then
        echo "install-deps: VENV=$venv is not this tree's venv as it stands (made for other requirements or" \
             "for another tree): it is not remade here, since it may be another tree's; make it in its own" \
             "tree, or give VENV= a new directory, or leave VENV= out for this tree's .venv" >&2
        exit 1
    fi
    if [ -L "$venv" ]; then # --clear would empty the link's target, another tree's venv
        echo "install-deps: $venv is a symlink (to $(readlink "$venv")); the project makes its own venv there:" \
             "remove the link and run make again" >&2
        exit 1
    fi
    local py=${PYTHON:-python3}
    echo "install-deps: creating Python venv $venv with $($py --version 2>&1)" >&2
    "$py" -m venv --clear "$venv"
    "$venv/bin/pip" install -q --disable-pip-version-check -r "$req" </dev/null
    "$venv/bin/pip" install -q --disable-pip-version-check --no-deps --no-build-isolation -e "$top/tools" </dev/null
    echo "$want" > "$stamp"
}

case "${1:-}" in
    sil)  need_pkgs "${pkgs_sil[@]}" ;;
    test) need_pkgs "${pkgs_test[@]}" ;;
    spy)  need_pkgs "${pkgs_spy[@]}" ;;
    venv) make_venv "${2:-}" ;;
    *) echo "usage: $0 sil|test|spy|venv" >&2; exit 2 ;;
esac
