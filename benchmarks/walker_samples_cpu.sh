#!/usr/bin/env bash
# The walker's two landscape samples for docs/paper-gpu (6,561 of its 531,441 controllers x 2
# repeats x 3 periods, under realistic and ussr2008 physics), computed on this CPU beside the GPU
# run, from and back into the checkpoints committed in docs/paper-gpu/landscapes.
#
#   bash benchmarks/walker_samples_cpu.sh start   # one background process per preset (2 cores)
#   bash benchmarks/walker_samples_cpu.sh save    # copy what is further on into docs/, then commit
#   bash benchmarks/walker_samples_cpu.sh status
#
# The processes work in runs/land-cpu (only sweep.json and sweep.toml of the paper run, so that a
# GPU call's new run.tgz unpacked into runs/paper-gpu cannot touch them) and log to
# runs/land-cpu/walker-PHYSICS.log. They checkpoint every 10 s (an atomic rename), so a kill
# loses at most a batch, and `start` again continues from the further-on checkpoint of the two
# places. The report later continues each landscape from its finished sample, adding the
# controllers the walker's trials end on (docs/paper-gpu/README.md).
set -euo pipefail
cd "$(dirname "$0")/.."
py=${PYTHON:-.venv/bin/python}
dir=runs/land-cpu
docs=docs/paper-gpu/landscapes
progress() {  # runs done in a checkpoint, -1 when there is none
    PYTHONPATH=. "$py" -c "import sys; from mjx_atron.study.landscape import checkpoint_progress as p
r = p(sys.argv[1]); print(r[0] if r else -1)" "$1"
}
further() {  # copy $1 over $2 when $1 holds more runs
    [ -f "$1" ] || return 0
    if [ "$(progress "$1")" -gt "$(progress "$2")" ]; then cp "$1" "$2.tmp" && mv "$2.tmp" "$2"; fi
}
case "${1:-}" in
start)
    mkdir -p "$dir/landscapes"
    tar xzf docs/paper-gpu/run.tgz -C "$dir" --strip-components 1 paper-gpu/sweep.json \
        paper-gpu/sweep.toml
    for physics in ussr2008 realistic; do
        name=landscape-walker-$physics.partial.npz
        if pgrep -f "landscapes-only --group walker__$physics" >/dev/null; then
            echo "walker__$physics: running already"; continue
        fi
        further "$docs/$name" "$dir/landscapes/$name"
        PYTHONPATH=. nohup "$py" -m mjx_atron report "$dir" --landscapes-only --group \
            "walker__$physics" --landscape-limit 6561 >> "$dir/walker-$physics.log" 2>&1 &
        echo "walker__$physics: started (log $dir/walker-$physics.log)"
    done
    ;;
save)
    mkdir -p "$docs"
    for physics in ussr2008 realistic; do
        name=landscape-walker-$physics.partial.npz
        further "$dir/landscapes/$name" "$docs/$name"
    done
    bash "$0" status
    ;;
status)
    for physics in ussr2008 realistic; do
        name=landscape-walker-$physics.partial.npz
        echo "walker__$physics: here $(progress "$dir/landscapes/$name"), committed" \
            "$(progress "$docs/$name") of 13,122 runs; $(tail -c 200 "$dir/walker-$physics.log" \
            2>/dev/null | tr '\r' '\n' | grep . | tail -1)"
    done
    ;;
*)
    echo "usage: bash benchmarks/walker_samples_cpu.sh start|save|status" >&2; exit 2
    ;;
esac
