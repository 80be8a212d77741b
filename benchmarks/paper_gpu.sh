#!/usr/bin/env bash
# Continue sweeps/paper.toml on a GPU for at most SECONDS, then pack its run folder for the trip
# back: how docs/paper-gpu was run, a few device calls at a time (`--resume` between them).
#
#   bash benchmarks/paper_gpu.sh SECONDS [OUT]
#
# Reads the folder so far from $PAPER_GPU_TGZ (default docs/paper-gpu/run.tgz, committed between
# sessions) when there. SIGTERM at SECONDS lets the sweep finish and write the chunk in flight
# (a minute or so, plus a compile under way; SIGKILL 150 s later), so nothing is lost. The
# folder goes to OUT/paper-gpu.tgz.* (15 MB pieces: `cat OUT/paper-gpu.tgz.* | tar xzf - -C
# runs`), jax's compilation cache to OUT/jax-cache.tgz.* (unpack into .jax-cache and carry it).
# Once the sweep is complete, the time left computes its ground-truth landscapes on the GPU
# (`report --landscape-limit 6561`; one cut short continues from its checkpoint next call).
set -uo pipefail
# The factorizations docs/paper-gpu was started with (block-wise, one-kernel Cholesky: 1.42x the
# library's on the packed world, benchmarks/NOTES.md 2026-12-15); resume refuses any other.
export MJX_ATRON_BLOCK_SOLVE=${MJX_ATRON_BLOCK_SOLVE:-1} MJX_ATRON_SMALL_CHOLESKY=${MJX_ATRON_SMALL_CHOLESKY:-1}
# Jax's compilation cache in the tree, so that `carry: [".jax-cache"]` brings the last call's
# programs (a cache hit needs the same jax, GPU model and program; anything else compiles anew).
export MJX_ATRON_CACHE_DIR=${MJX_ATRON_CACHE_DIR:-$PWD/.jax-cache}
secs=$1
out=${2:-${OUT:-.}}
tgz=${PAPER_GPU_TGZ:-docs/paper-gpu/run.tgz}
mkdir -p runs
# A warm device machine keeps ignored folders between calls: there runs/paper-gpu is the last
# call's folder, newer than the tgz that travelled with the tree (marker written below).
if [ -f runs/.paper-gpu-local ] && [ -d runs/paper-gpu ]; then
    echo "continuing runs/paper-gpu left by the last call on this machine"
elif [ -f "$tgz" ]; then rm -rf runs/paper-gpu && tar xzf "$tgz" -C runs; fi
rm -f runs/.paper-gpu-local
# Landscape checkpoints computed on a CPU beside the run (the walker's samples, `report
# --landscapes-only`) are committed apart, in docs/paper-gpu/landscapes: into the folder, where
# the report continues them, unless that landscape is there already (finished or further on).
for cp in docs/paper-gpu/landscapes/*.partial.npz; do
    [ -f "$cp" ] && [ -d runs/paper-gpu ] || continue
    name=$(basename "$cp")
    [ -f "runs/paper-gpu/landscapes/${name%.partial.npz}.csv" ] && continue
    mkdir -p runs/paper-gpu/landscapes
    [ -e "runs/paper-gpu/landscapes/$name" ] || cp "$cp" runs/paper-gpu/landscapes/
done
resume=()
if [ -d runs/paper-gpu ]; then resume=(--resume); fi
# A call cut off by the device's time limit brings back what is under OUT, so snapshots of the
# folder go there as it grows: taken only when nothing in it has changed for 6 s (a chunk's four
# groups are written within a second, 43 s apart) and kept only if nothing changed while tar
# read it, so each is a state that a kill between chunks would have left. Atomic by rename.
snapshot() {  # $1: name in OUT, $2: folder, $3 $4: tar's -C folder and member
    local stamp="$out/.stamp-$1" tgz="$out/$1.tgz.aa"
    [ -d "$2" ] || return 1
    [ -f "$tgz" ] && ! find "$2" -newer "$tgz" | grep -q . && return 0
    find "$2" -mmin -0.1 | grep -q . && return 1
    touch "$stamp"
    tar czf "$out/.$1.tmp" -C "$3" "$4" || return 1
    if find "$2" -newer "$stamp" | grep -q .; then rm -f "$out/.$1.tmp"; return 1; fi
    mv "$out/.$1.tmp" "$tgz"
}
rm -f "$out/.stop"
(
    while [ ! -f "$out/.stop" ]; do
        sleep 5
        snapshot paper-gpu-snap runs/paper-gpu runs paper-gpu
        snapshot jax-cache "$MJX_ATRON_CACHE_DIR" "$MJX_ATRON_CACHE_DIR" .
    done
) &
snapper=$!
timeout -k 150 "$secs" python3 -m mjx_atron sweep sweeps/paper.toml --out runs/paper-gpu \
    --pack 4 "${resume[@]}" > "$out/sweep.log" 2>&1
rc=$?
echo "sweep exit $rc"
tr '\r' '\n' < "$out/sweep.log" | grep -v '^$' | tail -4
left=$((secs - SECONDS))
if [ $rc -eq 0 ] && [ $left -gt 30 ]; then
    # the ground truth on the GPU: every landscape lands in runs/paper-gpu/landscapes as it is
    # computed, so the report (again on a CPU: `report ... --out docs/paper-gpu`) reads them
    rm -rf runs/paper-gpu-report
    timeout -k 20 "$left" python3 -m mjx_atron report runs/paper-gpu --out runs/paper-gpu-report \
        --landscape-limit 6561 > "$out/report.log" 2>&1
    echo "report exit $?"
    tail -3 "$out/report.log"
fi
touch "$out/.stop"; wait $snapper
rm -f "$out"/paper-gpu-snap.tgz.* "$out"/jax-cache.tgz.* "$out"/.stamp-* "$out"/.*.tmp "$out/.stop"
tar czf - -C runs paper-gpu | split -b 15M - "$out/paper-gpu.tgz."
touch runs/.paper-gpu-local
if [ -d "$MJX_ATRON_CACHE_DIR" ]; then
    tar czf - -C "$MJX_ATRON_CACHE_DIR" . | split -b 15M - "$out/jax-cache.tgz."
fi
ls -la "$out"
