"""The physics engines by name: the registry every default and CLI choice reads (no jax; the
implementations are sim/physics.py's).
"""

ENGINES = {
    "jax": "MJX's jax implementation: XLA programs on any jax device",
    "warp": "MuJoCo Warp inside MJX (warp-lang): about 100 kernels a step, CUDA graphs",
}
