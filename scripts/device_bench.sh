#!/usr/bin/env bash
# The CPU and GPU paths side by side on the machine this runs on (issue 12).
# Meant for a machine with a real GPU: builds the release example
# backend_table and writes its markdown table to ${OUT:-.}/backend_table.md,
# with the GPU's name (nvidia-smi, when there is one) and the CPU's.
# Usage: scripts/device_bench.sh [--quick] [--reps N]
set -euo pipefail
cd "$(dirname "$0")/.."
out=${OUT:-.}
mkdir -p "$out"
{
  echo "date: $(date -u +%Y-%m-%dT%H:%MZ)"
  echo "cpu: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ //') ($(nproc) cores)"
  if command -v nvidia-smi >/dev/null; then
    echo "gpu: $(nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader)"
  fi
  echo
} > "$out/backend_table.md"
cargo build --release --example backend_table
target/release/examples/backend_table "$@" --out "$out/table.tmp"
cat "$out/table.tmp" >> "$out/backend_table.md"
rm -f "$out/table.tmp"
cat "$out/backend_table.md"
