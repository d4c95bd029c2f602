#!/usr/bin/env bash
# core_build_guards.sh - the firmware core's compile- and link-time guards
# (make test-core-guards, mk/unit.mk).
#
# Each case compiles (or links) a small program with the flags a user might
# use and checks the result: a refused build must fail WITH the guard's own
# message (a failure for any other reason is a failure of the test), an
# accepted one must succeed.  Every "refused" case has an accepted twin with
# the same compiler and files but without the offending flag, so a broken
# compiler setup cannot make the refusals pass.
#
#   tests/unit/core_build_guards.sh OUTDIR
#   env: CC (gcc), ARM_CC (arm-none-eabi-gcc), ARM_OBJDUMP
set -u
OUT=${1:?usage: core_build_guards.sh OUTDIR}
CC=${CC:-gcc}
ARM_CC=${ARM_CC:-arm-none-eabi-gcc}
ARM_OBJDUMP=${ARM_OBJDUMP:-${ARM_CC%gcc}objdump}
TOP=$(cd "$(dirname "$0")/../.." && pwd)
INC="-I$TOP/firmware/core/include"
CORE="$TOP/firmware/core/src/dat.c"
WARN="-Wall -Wextra -Werror"
mkdir -p "$OUT"
fails=0
cases=0

pass() { echo "PASS  $1"; }
fail() { echo "FAIL  $1"; shift; [ $# -gt 0 ] && printf '      %s\n' "$@"; fails=$((fails + 1)); }

# expect_refused NAME MESSAGE-REGEX COMMAND...: COMMAND fails, its output matches
expect_refused() {
    local name=$1 re=$2 log="$OUT/$1.log"
    shift 2
    cases=$((cases + 1))
    if "$@" >"$log" 2>&1; then
        fail "$name" "accepted, expected refusal matching: $re" "command: $*"
    elif grep -Eq -- "$re" "$log"; then
        pass "$name"
    else
        fail "$name" "refused, but not with a message matching: $re" "command: $*" "$(head -n 5 "$log")"
    fi
}

# expect_ok NAME COMMAND...: COMMAND succeeds
expect_ok() {
    local name=$1 log="$OUT/$1.log"
    shift
    cases=$((cases + 1))
    if "$@" >"$log" 2>&1; then
        pass "$name"
    else
        fail "$name" "command failed: $*" "$(head -n 5 "$log")"
    fi
}

ARITHS="DOUBLE FLOAT FIXED"

# ---------------------------------------------------------------- 1. IEEE semantics
# -ffast-math / -ffinite-math-only / -Ofast make the NaN/Inf checks fold away.
IEEE_RE='NaN/Inf checks need IEEE-754 semantics.*without -ffast-math'
for a in $ARITHS; do
    for f in -ffast-math -ffinite-math-only -Ofast; do
        expect_refused "ieee-${a,,}$f" "$IEEE_RE" \
            "$CC" -std=c11 $WARN -O2 $f -DDAT_ARITH_$a $INC -c "$CORE" -o "$OUT/ieee.o"
    done
    expect_ok "ieee-${a,,}-plain" "$CC" -std=c11 $WARN -O2 -DDAT_ARITH_$a $INC -c "$CORE" -o "$OUT/ieee.o"
done

echo "core build guards: $((cases - fails)) of $cases cases passed"
[ $fails -eq 0 ]
