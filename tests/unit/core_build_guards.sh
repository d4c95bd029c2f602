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

# ---------------------------------------------------------------- 2. no FMA contraction
# dat.c switches contraction off itself: GCC's gnu11/gnu17 default is
# -ffp-contract=fast.  Target: no fused instruction in the M4F dat.o.
FUSED_RE='[[:space:]](vfma|vfms|vfnma|vfnms|vmla|vmls|vnmla|vnmls)'
M4F="-mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard"
if command -v "$ARM_CC" >/dev/null 2>&1; then
    for std in gnu17 gnu11 c11; do
        name="fma-m4f-float-$std"
        cases=$((cases + 1))
        if "$ARM_CC" -std=$std $WARN -O2 $M4F -DDAT_ARITH_FLOAT $INC -c "$CORE" -o "$OUT/$name.o" >"$OUT/$name.log" 2>&1; then
            n=$("$ARM_OBJDUMP" -d "$OUT/$name.o" | grep -cE "$FUSED_RE")
            [ "$n" -eq 0 ] && pass "$name" || fail "$name" "$n fused multiply-add instructions in dat.o"
        else
            fail "$name" "compile failed" "$(head -n 5 "$OUT/$name.log")"
        fi
    done
else
    fail "fma-m4f" "$ARM_CC not installed"
fi
# Host: dat.h's promise, w of dat_filter_output == w dat_step uses, with
# contraction allowed and FMA available (needs a CPU with FMA to run).
if grep -qw fma /proc/cpuinfo 2>/dev/null; then
    for a in DOUBLE FLOAT; do
        for cc in "$CC"; do
            name="fma-host-$(basename "$cc")-${a,,}"
            cases=$((cases + 1))
            if "$cc" -std=gnu11 $WARN -O2 -mfma -DDAT_ARITH_$a $INC "$TOP/tests/unit/core_w_same.c" "$CORE" \
                    -o "$OUT/$name" >"$OUT/$name.log" 2>&1; then
                if "$OUT/$name" >>"$OUT/$name.log" 2>&1; then pass "$name"; else fail "$name" "$(tail -n 1 "$OUT/$name.log")"; fi
            else
                fail "$name" "compile failed" "$(head -n 5 "$OUT/$name.log")"
            fi
        done
    done
else
    echo "SKIP  fma-host-*: this CPU has no FMA"
fi

# ---------------------------------------------------------------- 3. ABI flavour at link time
# dat.o and the application built with different arithmetics or layout
# limits must not link: the undefined reference names the application's
# flavour, and dat.o's own symbol names the other.
APP="$TOP/tests/unit/guards/abi_app.c"
# abi_case NAME "CORE FLAGS" "APP FLAGS" APP-NAME-REGEX CORE-NAME-REGEX
abi_case() {
    local name=$1 cf=$2 af=$3 app_re=$4 core_re=$5
    "$CC" -std=c11 $WARN -O2 $cf $INC -c "$CORE" -o "$OUT/$name-dat.o" >"$OUT/$name-dat.log" 2>&1 &&
        "$CC" -std=c11 $WARN -O2 $af $INC -c "$APP" -o "$OUT/$name-app.o" >"$OUT/$name-app.log" 2>&1 || {
        cases=$((cases + 1))
        fail "$name" "compile failed" "$(cat "$OUT/$name-dat.log" "$OUT/$name-app.log" | head -n 5)"
        return
    }
    expect_refused "$name" "undefined reference to .$app_re'" \
        "$CC" "$OUT/$name-app.o" "$OUT/$name-dat.o" -o "$OUT/$name"
    cases=$((cases + 1))
    if nm "$OUT/$name-dat.o" | grep -Eq " T $core_re\$"; then pass "$name-core-symbol"; else
        fail "$name-core-symbol" "dat.o does not define $core_re"; fi
}
abi_case abi-fixed-vs-double "-DDAT_ARITH_FIXED" "" dat_init_double_n8_d3 dat_init_fixed_q15_dt31_rp20_n8_d3
abi_case abi-double-vs-float "-DDAT_ARITH_DOUBLE" "-DDAT_ARITH_FLOAT" dat_init_float_n8_d3 dat_init_double_n8_d3
abi_case abi-neighbors "-DDAT_ARITH_FLOAT -DDAT_MAX_NEIGHBORS=4" "-DDAT_ARITH_FLOAT" dat_init_float_n8_d3 dat_init_float_n4_d3
abi_case abi-dim "-DDAT_ARITH_DOUBLE -DDAT_MAX_DIM=2" "-DDAT_ARITH_DOUBLE" dat_init_double_n8_d3 dat_init_double_n8_d2
abi_case abi-fixed-frac "-DDAT_ARITH_FIXED -DDAT_FIXED_FRAC=12" "-DDAT_ARITH_FIXED" \
    dat_init_fixed_q15_dt31_rp20_n8_d3 dat_init_fixed_q12_dt31_rp17_n8_d3
abi_case abi-fixed-relpos "-DDAT_ARITH_FIXED -DDAT_FIXED_RELPOS_FRAC=23" "-DDAT_ARITH_FIXED" \
    dat_init_fixed_q15_dt31_rp20_n8_d3 dat_init_fixed_q15_dt31_rp23_n8_d3
# the same settings on both sides (an expression as the limit, as a user
# configuration header may write it): links and runs
for a in DOUBLE FLOAT FIXED; do
    name="abi-same-${a,,}"
    expect_ok "$name" "$CC" -std=c11 $WARN -O2 -DDAT_ARITH_$a "-DDAT_MAX_NEIGHBORS=(2*5)" $INC "$APP" "$CORE" -o "$OUT/$name"
    expect_ok "$name-runs" "$OUT/$name"
done

# ---------------------------------------------------------------- 4. dat.h from C++
CXX=${CXX:-g++}
for a in $ARITHS; do
    name="cxx17-${a,,}"
    cases=$((cases + 1))
    if ! "$CC" -std=c11 $WARN -O2 -DDAT_ARITH_$a $INC -c "$CORE" -o "$OUT/$name-dat.o" >"$OUT/$name.log" 2>&1; then
        fail "$name" "dat.c compile failed" "$(head -n 5 "$OUT/$name.log")"
    elif ! "$CXX" -std=c++17 $WARN -O2 -DDAT_ARITH_$a $INC -c "$TOP/tests/unit/guards/cxx_app.cpp" \
            -o "$OUT/$name-app.o" >>"$OUT/$name.log" 2>&1; then
        fail "$name" "g++ -std=c++17 failed on dat.h" "$(grep -m 3 error "$OUT/$name.log")"
    elif ! "$CXX" "$OUT/$name-app.o" "$OUT/$name-dat.o" -o "$OUT/$name" >>"$OUT/$name.log" 2>&1; then
        fail "$name" "link failed" "$(tail -n 3 "$OUT/$name.log")"
    elif ! "$OUT/$name"; then
        fail "$name" "the C++ program's step gave a wrong result (exit $?)"
    else
        pass "$name"
    fi
done

# ---------------------------------------------------------------- 6. double is binary64
# clang --target=avr: double is 32 bits unless -mdouble=64.  No C library
# for AVR here: tests/unit/guards/freestanding stands in for string.h/math.h.
FS="-ffreestanding -isystem $TOP/tests/unit/guards/freestanding"
B64_RE='double must be IEEE-754 binary64'
if command -v clang >/dev/null 2>&1 && clang --target=avr -mmcu=atmega328p -x c -c /dev/null -o "$OUT/avr-probe.o" 2>/dev/null; then
    for a in $ARITHS; do
        expect_refused "binary64-avr-${a,,}" "$B64_RE" \
            clang --target=avr -mmcu=atmega328p $FS -std=c11 $WARN -O2 -DDAT_ARITH_$a $INC -c "$CORE" -o "$OUT/avr.o"
        expect_ok "binary64-avr-mdouble64-${a,,}" \
            clang --target=avr -mmcu=atmega328p -mdouble=64 $FS -std=c11 $WARN -O2 -DDAT_ARITH_$a $INC -c "$CORE" -o "$OUT/avr.o"
    done
else
    fail "binary64-avr" "clang with the AVR target not available"
fi

# ---------------------------------------------------------------- DAT_R of an integer
for a in $ARITHS; do
    name="dat-r-${a,,}"
    expect_ok "$name" "$CC" -std=c11 $WARN -Wdouble-promotion -O2 -DDAT_ARITH_$a $INC \
        "$TOP/tests/unit/guards/dat_r.c" -o "$OUT/$name"
    expect_ok "$name-runs" "$OUT/$name"
done

echo "core build guards: $((cases - fails)) of $cases cases passed"
[ $fails -eq 0 ]
