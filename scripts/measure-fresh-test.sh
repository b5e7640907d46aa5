#!/usr/bin/env bash
# The first `cargo test` on a fresh clone (BENCHMARKS.md, "Test suite build").
#
#   scripts/measure-fresh-test.sh COMMIT [LOG]
#
# Clones REPO (default /work/main) at COMMIT into a fresh temporary folder,
# runs `cargo fetch` (downloads are not timed), then times the tests with
# /usr/bin/time -v, CI=true (as .ci/run: the GPU and browser tests run) and
# CARGO_TARGET_DIR inside the clone (nothing built before is reused). The
# command is the README's of that commit: `cargo test --tests && cargo test
# --doc` where the README says so (issue 28 on), else `cargo test`.
#
# Writes to LOG (default /tmp/fresh-test-SHORT.log) the wall time, the build
# part (the sum of cargo's "Finished ... in T" lines: compiling, before
# any test runs) and the run part (wall minus build: the tests, and the
# doctests' own compilation), CPU time, peak memory, the target folder's
# size, the load before and after, and the full output. Run it on an idle
# machine, one measurement at a time; KEEP=1 keeps the clone; TEST_CMD
# replaces the command (to check the script on a small build).
set -euo pipefail

commit="${1:?usage: $0 COMMIT [LOG]}"
repo="${REPO:-/work/main}"
short="$(git -C "$repo" rev-parse --short "$commit")"
full="$(git -C "$repo" rev-parse "$commit")"
log="${2:-/tmp/fresh-test-$short.log}"
work="$(mktemp -d /tmp/fresh-test-XXXXXX)"
clone="$work/locspace-gpu"
if [ "${KEEP:-0}" != 1 ]; then
  trap 'rm -rf "$work"' EXIT
fi

git clone -q --no-local "$repo" "$clone"
git -C "$clone" checkout -q --detach "$full"
cd "$clone"

if [ -n "${TEST_CMD:-}" ]; then
  test_cmd="$TEST_CMD"
elif grep -q "cargo test --tests && cargo test --doc" README.md; then
  test_cmd="cargo test --tests && cargo test --doc"
else
  test_cmd="cargo test"
fi

export CARGO_TARGET_DIR="$clone/target"
export CI=true
unset RUSTFLAGS RUSTDOCFLAGS CARGO_INCREMENTAL CARGO_BUILD_JOBS
cargo fetch --locked -q

out="$work/output.txt"
times="$work/time.txt"
load_before="$(uptime)"
status=0
/usr/bin/time -v -o "$times" bash -c "$test_cmd" >"$out" 2>&1 || status=$?
load_after="$(uptime)"

# Seconds of a /usr/bin/time "h:mm:ss" or "m:ss.ss" field.
secs() { awk -F: '{ s = 0; for (i = 1; i <= NF; i++) s = s * 60 + $i; printf "%.1f", s }'; }
# Seconds of every cargo "Finished ... in 4m 48s" / "in 48.21s", summed.
build_secs() {
  sed -n 's/.*Finished .* in \(.*\)$/\1/p' "$out" | awk '{
    t = 0
    for (i = 1; i <= NF; i++) {
      v = $i
      if (v ~ /h$/) { sub(/h$/, "", v); t += v * 3600 }
      else if (v ~ /m$/) { sub(/m$/, "", v); t += v * 60 }
      else if (v ~ /s$/) { sub(/s$/, "", v); t += v }
    }
    sum += t
  } END { printf "%.1f", sum }'
}
mmss() { awk -v s="$1" 'BEGIN { printf "%d:%04.1f", int(s / 60), s - 60 * int(s / 60) }'; }

wall="$(sed -n 's/.*Elapsed (wall clock) time (h:mm:ss or m:ss): //p' "$times" | secs)"
build="$(build_secs)"
run="$(awk -v w="$wall" -v b="$build" 'BEGIN { printf "%.1f", w - b }')"
user="$(sed -n 's/.*User time (seconds): //p' "$times")"
sys="$(sed -n 's/.*System time (seconds): //p' "$times")"
rss="$(sed -n 's/.*Maximum resident set size (kbytes): //p' "$times")"
target_size="$(du -sh "$CARGO_TARGET_DIR" | cut -f1)"

{
  echo "commit      $full ($(git log -1 --format=%s | cut -c1-80))"
  echo "command     $test_cmd   (CI=true, CARGO_TARGET_DIR=<clone>/target, after cargo fetch)"
  echo "exit status $status"
  echo "wall        $(mmss "$wall") ($wall s)"
  echo "build       $(mmss "$build") ($build s: cargo's Finished lines)"
  echo "run         $(mmss "$run") ($run s: wall - build)"
  echo "CPU         user $user s + system $sys s"
  echo "peak RSS    $rss kB"
  echo "target      $target_size"
  echo "machine     $(nproc) cores; $(rustc --version); chromium: $(command -v chromium || echo none); lavapipe: $(ls /usr/share/vulkan/icd.d/lvp_icd*.json 2>/dev/null | head -1 || echo none)"
  echo "load before $load_before"
  echo "load after  $load_after"
  echo "date        $(date -u +%Y-%m-%dT%H:%MZ)"
  echo
  echo "== /usr/bin/time -v"
  cat "$times"
  echo
  echo "== output"
  cat "$out"
} >"$log"
sed -n 1,13p "$log"
echo "log: $log"
exit "$status"
