#!/usr/bin/env bash
# Build the two folders that carry what an offline GPU host lacks, for `warp_gpu.sh install`:
#   .dev   site.tar.xz (mujoco, mujoco-mjx, trimesh and mcap unpacked from their wheels, without
#          mujoco's experimental studio and MJX's test data: about 7 MB) and warp-lang's part a
#   .dev2  warp-lang's parts b and c
# each with assemble.sh and warp.sha256, both under the 64 MiB a device call carries beside this
# tree (about 10 MB). Run from the project root on a machine with package access:
#
#   bash benchmarks/warp_transfer.sh        # then: call A carries [".dev"], call B [".dev2"]
set -euo pipefail
cd "$(dirname "$0")/.."
[ -f .wpall/warp.part.c ] || bash ../shared/gpu/warp-parts.sh 1.18.0 30
[ -f .whl/install.sh ] || bash ../shared/gpu/fetch-wheels.sh
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for w in mujoco-3 mujoco_mjx trimesh mcap; do
    (cd "$tmp" && unzip -q -o "$OLDPWD"/.whl/$w*.whl)
done
# what a run never imports: the studio app (41 MB) and MJX's own test models (16 MB)
rm -rf "$tmp/mujoco/experimental" "$tmp/mujoco/mjx/test_data"
rm -rf .dev .dev2 && mkdir .dev .dev2
tar cf - -C "$tmp" . | xz -T0 -9 > .dev/site.tar.xz
cp .wpall/warp.part.a .wpall/assemble.sh .wpall/warp.sha256 .dev/
cp .wpall/warp.part.b .wpall/warp.part.c .wpall/assemble.sh .wpall/warp.sha256 .dev2/
for d in /.dev/ /.dev2/; do
    grep -qx "$d" .git/info/exclude 2>/dev/null || echo "$d" >> .git/info/exclude
done
du -sh .dev .dev2
