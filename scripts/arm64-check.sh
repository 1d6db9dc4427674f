#!/usr/bin/env bash
# `make check-arm64`: cross-compile the firmware tree for the Raspberry Pi (arm64, Debian 12) and
# run its C++ unit tests under qemu-aarch64-static. See firmware/cross/README.md.
# Last line: `arm64: built=N build_failed=F tests_passed=M tests_failed=K qemu_limited=L`; exit
# status non-zero when anything failed to build or a test failed. The L tests listed, with the
# reason, in firmware/cross/qemu-limits.txt cannot pass under qemu-user; their failures are printed
# every run but not counted in K (ARM64_STRICT=1 counts them).
#
# Environment: ARM64_DIR (default build-arm64: sysroot/ and firmware/ under it), ARM64_JOBS
# (default 2), CMAKE_BUILD_TYPE (default RelWithDebInfo, as the normal build).
set -uo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
ARM64_DIR=${ARM64_DIR:-build-arm64}
export ARM64_DIR
JOBS=${ARM64_JOBS:-2}
B="$ARM64_DIR/firmware"
adir=$(mkdir -p "$ARM64_DIR" && cd "$ARM64_DIR" && pwd)  # absolute, for CMake and qemu
now() { date +%s.%N; }
secs() { awk -v a="$1" -v b="$2" 'BEGIN{printf "%.1f", b - a}'; }

t0=$(now)
scripts/arm64-setup.sh || { echo "arm64: set-up failed"; exit 1; }
t1=$(now)

# Configure. Test discovery at test time (PRE_TEST): a gtest program is then run in emulation
# only by ctest, and a test program that cannot list its tests under qemu fails as a test instead
# of failing the build.
mkdir -p "$B"
if ! nice -n 19 cmake -S firmware -B "$B" -G Ninja -DCMAKE_BUILD_TYPE="${CMAKE_BUILD_TYPE:-RelWithDebInfo}" \
    -DCMAKE_TOOLCHAIN_FILE="$root/firmware/cross/aarch64-linux-gnu.cmake" \
    -DPOOLCAP_ARM64_SYSROOT="$adir/sysroot" \
    -DCMAKE_GTEST_DISCOVER_TESTS_DISCOVERY_MODE=PRE_TEST > "$B/configure.log" 2>&1; then
  cat "$B/configure.log"
  echo "arm64: configure failed"; echo "arm64: built=0 build_failed=1 tests_passed=0 tests_failed=0 qemu_limited=0"
  exit 1
fi

# Build everything (-k 0: every target that can be built is, so one failure hides no other).
nice -n 19 cmake --build "$B" -j"$JOBS" -- -k 0 > "$B/build.log" 2>&1
build_rc=$?
t2=$(now)
build_failed=$(grep -c '^FAILED: ' "$B/build.log")
if [ "$build_rc" != 0 ]; then
  echo "arm64: build failed ($build_failed targets; the errors from $B/build.log):"
  grep -E '^FAILED: |error:|undefined reference' "$B/build.log" | head -60
  [ "$build_failed" -gt 0 ] || build_failed=1
fi
# What was built: the arm64 programs and shared libraries (ELF machine 183 = AArch64) and the
# static libraries, outside CMake's own scratch folders.
built=0
while IFS= read -r -d '' f; do
  case "$f" in
    *.a) built=$((built + 1)) ;;
    *) [ "$(od -An -tu2 -j18 -N2 "$f" 2>/dev/null | tr -d ' ')" = 183 ] &&
       [ "$(head -c4 "$f" | od -An -tx1 | tr -d ' ')" = 7f454c46 ] && built=$((built + 1)) ;;
  esac
done < <(find "$B" -path '*/CMakeFiles' -prune -o -type f \( -name '*.a' -o -name '*.so' -o -perm -u+x \) -print0)
wrong=$(find "$B" -path '*/CMakeFiles' -prune -o -type f -perm -u+x -print0 |
        xargs -0 -r sh -c 'for f; do [ "$(head -c4 "$f" | od -An -tx1 | tr -d " ")" = 7f454c46 ] &&
          [ "$(od -An -tu2 -j18 -N2 "$f" | tr -d " ")" != 183 ] && echo "$f"; done' sh)
if [ -n "$wrong" ]; then
  echo "arm64: programs that are not AArch64 (the toolchain file was not used?):"; echo "$wrong"
  build_failed=$((build_failed + 1))
fi
echo "arm64: build ${built} arm64 binaries and libraries, ${build_failed} failed, $(secs "$t1" "$t2") s"

# Test, one part at a time (a summary line per part).
passed=0; failed=0; limited=0; summary=(); limited_lines=(); failed_lines=()
limits=firmware/cross/qemu-limits.txt
replay_env="LD_PRELOAD=$adir/firmware/replay/libpoolcap-v4l2replay.so"
replay_env+=",POOLCAP_REPLAY_FILE=$root/tests/vectors/v4l2rec/good.v4l2rec,POOLCAP_REPLAY_DEVICE=/dev/video7"
for part in lib/v4l2rec lib/capture lib/segment lib/store lib/trigger replay tools poolcapd syncd; do
  # a part with tests: its CTestTestfile includes a gtest list (or adds a test); the count comes
  # from ctest's own summary, since a list can only be read by running the program under qemu
  grep -qE '^(include|add_test)\(' "$B/$part/CTestTestfile.cmake" 2>/dev/null || continue
  log="$B/$part/ctest-arm64.log"
  if [ "$part" = replay ]; then
    # test_v4l2replay re-executes itself with the replay library preloaded. A program under
    # qemu-user cannot execve() another arm64 program (that needs binfmt_misc, a setting of the
    # host kernel this check does not change), so qemu starts it with the environment the
    # re-execution would give it (the values of firmware/replay/tests/test_v4l2replay.cpp's main).
    QEMU_SET_ENV="$replay_env" nice -n 19 ctest --test-dir "$B/$part" -j"$JOBS" --output-on-failure > "$log" 2>&1
  else
    nice -n 19 ctest --test-dir "$B/$part" -j"$JOBS" --output-on-failure > "$log" 2>&1
  fi
  rc=$?
  # every test's result line: "k/n Test  #i: Name ....   Passed" or "***Failed" / "***Timeout" ...
  results=$(sed -nE 's/^ *[0-9]+\/[0-9]+ Test +#[0-9]+: ([^ ]+) [ .]*(\*\*\*)?([A-Za-z]+).*/\1 \3/p' "$log")
  p=0; f=0; x=0
  while read -r name status; do
    [ -n "$name" ] || continue
    limit=$(awk -v n="$name" '$1 == n {$1 = ""; print substr($0, 2)}' "$limits")
    if [ "$status" = Passed ]; then
      if [ -n "$limit" ]; then
        echo "arm64: $part: $name passed but is listed in firmware/cross/qemu-limits.txt: take it out"
        f=$((f + 1))
      else
        p=$((p + 1))
      fi
    elif [ -n "$limit" ] && [ -z "${ARM64_STRICT:-}" ]; then
      x=$((x + 1)); limited_lines+=("$name ($status): $limit")
    else
      f=$((f + 1)); failed_lines+=("$part: $name ($status)")
    fi
  done <<< "$results"
  if [ -z "$results" ] || { [ "$rc" != 0 ] && [ "$f" = 0 ] && [ "$x" = 0 ]; }; then
    # no result lines, or ctest failed without a failing test: ctest itself failed (e.g. a test
    # list that could not be read under qemu)
    f=$((f + 1)); failed_lines+=("$part: ctest failed (exit $rc) without a test result")
    echo "arm64: $part: ctest failed (exit $rc; from $log):"; tail -20 "$log"
  fi
  passed=$((passed + p)); failed=$((failed + f)); limited=$((limited + x))
  summary+=("$(printf '%-12s %3d passed %3d failed %3d qemu-limited' "$part" "$p" "$f" "$x")")
  [ "$f" = 0 ] || { echo "arm64: $part: failures (details in $log):"; grep -E '^\S+:[0-9]+: Failure' -A4 "$log" | head -40; }
done
# The programs a Pi runs: each starts under qemu with the arm64 libraries it links (libcamera,
# OpenCV, ...) and answers --help; poolcapd also reads the shipped configuration.
qemu=(qemu-aarch64-static -L "$adir/sysroot")
p=0; f=0
smoke() {  # smoke NAME COMMAND...: the usage text (exit 0 or 2, the programs' usage status) or "ok"
  local name=$1; shift
  local out rc; out=$(timeout 60 "${qemu[@]}" "$@" 2>&1); rc=$?
  if { [ "$rc" = 0 ] || [ "$rc" = 2 ]; } && grep -qE '^(usage: |.*: ok$)' <<< "$out"; then p=$((p + 1))
  else f=$((f + 1)); failed_lines+=("programs: $name"); echo "arm64: programs: $name failed:"; echo "$out" | tail -5; fi
}
for prog in poolcapd/poolcapd poolcapd/poolcapctl syncd/poolcap-syncd tools/poolcap-v4l2rec tools/segeval/poolcap-segeval; do
  [ -x "$B/$prog" ] && smoke "$(basename "$prog") --help" "$B/$prog" --help
done
[ -x "$B/poolcapd/poolcapd" ] && smoke "poolcapd --check-config" "$B/poolcapd/poolcapd" --check-config firmware/poolcapd/poolcapd.conf
passed=$((passed + p)); failed=$((failed + f))
summary+=("$(printf '%-12s %3d passed %3d failed %3d qemu-limited' programs "$p" "$f" 0)")

t3=$(now)
printf 'arm64: tests  %s\n' "${summary[@]}"
for l in "${limited_lines[@]}"; do echo "arm64: qemu-limited: $l"; done
for l in "${failed_lines[@]}"; do echo "arm64: FAILED: $l"; done
echo "arm64: set-up $(secs "$t0" "$t1") s, build $(secs "$t1" "$t2") s, tests $(secs "$t2" "$t3") s"
echo "arm64: built=$built build_failed=$build_failed tests_passed=$passed tests_failed=$failed qemu_limited=$limited"
[ "$build_failed" = 0 ] && [ "$failed" = 0 ]
