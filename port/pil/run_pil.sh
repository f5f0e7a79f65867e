#!/usr/bin/env bash
# Processor-in-the-loop: runs the `pil` firmware image (port/firmware/pil) in QEMU and
# writes DIR/summary.json in the format of `contour_sim`
# (sim_host/include/contour/sim/report.hpp), in the target's precision:
#   --target cortex-m4f  (default) STM32F405 class, -M netduinoplus2, float, 500 Hz grid
#   --target cortex-m7   STM32H743 class, -M mps2-an500, double, 1 kHz grid (pil only)
#
#   port/pil/run_pil.sh --case astroid|ellipse|FILE.csv --controller pid|joint-ilc|ccilc|newton-ilc
#                       --iterations N --out DIR [--seed S] [--bench] [--target T] [--elf FILE]
#
# The paper's cases run on `pil`, which holds them in flash; a CSV file (the format of
# `./run sim --case FILE.csv`) runs on `pil_load`, which reads it at run time over
# semihosting, checks it, and builds its reference and q_d on the target (its capacity,
# CONTOUR_PIL_LOAD_CAPACITY samples, is printed with a refusal).
#
# --bench runs QEMU with -icount shift=0 (deterministic SysTick) and also prints the
# target costs, `target_servo_tick_counts N`, `target_learning_update_per_sample_counts N`
# and the update's stages `target_learning_stage_<fk|cee|so3|ik>_counts N`, with
# `target_loop_200000_instructions_counts N` to convert counts to instructions (a count
# is ~6 instructions on netduinoplus2's 168 MHz SysTick, 40 on mps2-an500's 25 MHz, with
# one instruction a nanosecond under -icount shift=0); all written to
# DIR/target_counts.txt. Needs a learning controller and N >= 1 for all but the first.
#
# Expects the target's build, build/<target> (override with --elf, CONTOUR_PIL_ELF or
# CONTOUR_PIL_LOAD_ELF):
#   cmake --preset cortex-m4f && cmake --build --preset cortex-m4f --target pil pil_load
# The host equivalent of a run is
#   contour_sim ... --precision float --plant-precision float --grid-rate 500     (cortex-m4f)
#   contour_sim ... --precision double --plant-precision double --grid-rate 1000  (cortex-m7)
# Exit status: 0 done, 1 the run failed (message on stderr), 2 usage.
set -uo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=$(cd "$here/../.." && pwd)
elf=""
case_name="" controller="" iterations="" out="" seed=1 bench=0 target=cortex-m4f
timeout_s=${CONTOUR_PIL_TIMEOUT:-1800}

usage() {
  echo "run_pil.sh: $1" >&2
  echo "usage: run_pil.sh --case astroid|ellipse|FILE.csv --controller pid|joint-ilc|ccilc|newton-ilc --iterations N --out DIR [--seed S] [--bench] [--target cortex-m4f|cortex-m7] [--elf FILE]" >&2
  exit 2
}
die() {
  echo "run_pil.sh: $1" >&2
  exit 1
}

while [ $# -gt 0 ]; do
  case "$1" in
    --case) [ $# -ge 2 ] || usage "--case needs a value"; case_name=$2; shift 2 ;;
    --controller) [ $# -ge 2 ] || usage "--controller needs a value"; controller=$2; shift 2 ;;
    --iterations) [ $# -ge 2 ] || usage "--iterations needs a value"; iterations=$2; shift 2 ;;
    --out) [ $# -ge 2 ] || usage "--out needs a directory"; out=$2; shift 2 ;;
    --seed) [ $# -ge 2 ] || usage "--seed needs a value"; seed=$2; shift 2 ;;
    --elf) [ $# -ge 2 ] || usage "--elf needs a file"; elf=$2; shift 2 ;;
    --target) [ $# -ge 2 ] || usage "--target needs a value"; target=$2; shift 2 ;;
    --bench) bench=1; shift ;;
    -h|--help) usage "help" ;;
    *) usage "unknown argument '$1'" ;;
  esac
done
case "$target" in
  cortex-m4f) machine=netduinoplus2 ;;
  cortex-m7) machine=mps2-an500 ;;
  *) usage "--target is cortex-m4f or cortex-m7" ;;
esac
case "$case_name" in
  astroid|ellipse)
    image=pil
    [ -n "$elf" ] || elf=${CONTOUR_PIL_ELF:-$root/build/$target/firmware/pil.elf}
    ;;
  "") usage "--case is astroid, ellipse or a CSV file" ;;
  *)
    image=pil_load
    [ -f "$case_name" ] || usage "--case: no file '$case_name' (astroid, ellipse or a CSV file)"
    case_name=$(realpath "$case_name")
    # The image reads its command line as words separated by spaces, and writes the path
    # into summary.json as it is.
    [[ "$case_name" != *[[:space:][:cntrl:]\"\\]* ]] || usage "--case: the path '$case_name' holds a space, a control character, a quote or a backslash"
    [ "$target" = cortex-m4f ] || usage "--case FILE.csv: the pil_load image is built for cortex-m4f only"
    [ -n "$elf" ] || elf=${CONTOUR_PIL_LOAD_ELF:-$root/build/$target/firmware/pil_load.elf}
    ;;
esac
case "$controller" in pid|joint-ilc|ccilc|newton-ilc) ;; *) usage "--controller is pid, joint-ilc, ccilc or newton-ilc" ;; esac
[[ "$iterations" =~ ^[0-9]+$ ]] && [ "$iterations" -le 63 ] || usage "--iterations is a whole number 0..63 (the image keeps 64 passes)"
[[ "$seed" =~ ^[0-9]+$ ]] || usage "--seed is a whole number >= 0"
[ -n "$out" ] || usage "--out is required"

command -v qemu-system-arm >/dev/null || die "qemu-system-arm not found (apt-get install qemu-system-arm)"
[ -f "$elf" ] || die "no firmware image at $elf; build it with:
  cmake --preset $target && cmake --build --preset $target --target $image"
mkdir -p "$out" || die "cannot create $out"

args="--case $case_name --controller $controller --iterations $iterations --seed $seed"
# The image receives "<kernel> <args>" (semihosting SYS_GET_CMDLINE) in a 256-byte
# buffer; QEMU runs in the image's folder, so <kernel> is the file's name alone. Bytes,
# not characters, count (LC_ALL=C).
elf=$(realpath "$elf")
elf_dir=$(dirname "$elf") elf_name=$(basename "$elf")
bytes=$(LC_ALL=C; echo $((${#elf_name} + 1 + ${#args} + 8)))
[ "$bytes" -lt 256 ] || usage "the arguments are too long for the image's 255-byte command line (a shorter path to the file)"
qemu=(qemu-system-arm -M "$machine" -nographic -monitor none -serial none
      -semihosting-config enable=on,target=native)
if [ "$bench" = 1 ]; then
  qemu+=(-icount shift=0)
  args="$args --bench"
fi
log="$out/pil_console.log"
# The semihosting console arrives on QEMU's stderr; main's return value is QEMU's status.
(cd "$elf_dir" && timeout "$timeout_s" "${qemu[@]}" -kernel "$elf_name" -append "$args") >"$out/pil_qemu_stdout.log" 2>"$log"
rc=$?
if [ $rc -eq 124 ]; then
  die "QEMU did not finish within ${timeout_s} s (CONTOUR_PIL_TIMEOUT); console in $log"
fi
if [ $rc -ne 0 ]; then
  grep -E "^pil: |^FAULT|^ABORT|^ASSERT" "$log" >&2
  die "the $image image exited with status $rc; console in $log"
fi
if ! grep -q "^pil summary end$" "$log"; then
  die "the $image image printed no complete summary; console in $log"
fi
sed -n '/^pil summary begin$/,/^pil summary end$/p' "$log" | sed '1d;$d' >"$out/summary.json.tmp" &&
  mv "$out/summary.json.tmp" "$out/summary.json" || die "cannot write $out/summary.json"
if [ "$bench" = 1 ]; then
  grep -E "^target_(loop_200000_instructions|servo_tick|learning_update_per_sample|learning_stage_[a-z0-9]+)_counts [0-9]+$" "$log" | tee "$out/target_counts.txt"
fi
# The image says where it ran: an --elf or CONTOUR_PIL_ELF of another target is refused.
grep -q "\"target\": \"$target " "$out/summary.json" ||
  die "the image at $elf is not a $target image (summary.json: $(grep '"target"' "$out/summary.json"))"
passes=$(grep -c '"iteration":' "$out/summary.json")
echo "$case_name $controller ($image, $target): $passes passes; wrote $out/summary.json"
