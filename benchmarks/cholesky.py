"""What a Newton iteration's Cholesky factor-and-solve costs on the device, by matrix size.

    python benchmarks/cholesky.py [--out FILE.json]

MJX's Newton solver factors its dense nv x nv Hessian (jax.scipy.linalg.cho_factor: cuSOLVER
potrf on a GPU) and solves with it (two cuBLAS triangular solves) in every iteration. Times a
scan of `--reps` factor-and-solves for a batch of matrices: one robot alone (nv 14, 18), the
paper's eight robots packed in one world (nv 99), and the same world as eight padded 18 x 18
diagonal blocks (what a block-aware solve would do); each with the library calls and with
mjx_atron.batch.small_cholesky's one-kernel factor and solve.
"""

import argparse
import json
import time

import jax
import jax.numpy as jnp
import numpy as np
import small_cholesky  # (beside this script: the experiment, not the product)

SHAPES = [("quadrupedal alone", 40, 14), ("walker alone", 40, 18), ("4 packed", 40, 51),
          ("8 packed", 40, 99), ("8 packed as blocks", 320, 18)]  # fmt: skip


def spd(batch: int, n: int) -> np.ndarray:
    a = np.random.default_rng(0).normal(size=(batch, n, n)).astype(np.float32)
    return a @ a.transpose(0, 2, 1) + n * np.eye(n, dtype=np.float32)


def factor_solve(h, g):
    c = jax.scipy.linalg.cho_factor(h)
    return jax.scipy.linalg.cho_solve(c, g)


def small_factor_solve(h, g):
    return small_cholesky.solve(small_cholesky.factor(h), g)


def time_it(batch: int, n: int, reps: int, fn=factor_solve) -> float:
    h = jnp.asarray(spd(batch, n))
    g = jnp.ones((batch, n), jnp.float32)

    @jax.jit
    def run(h, g):
        def body(g, _):
            return jax.vmap(fn)(h, g) * 0.5 + 1.0, None

        return jax.lax.scan(body, g, None, reps)[0]

    jax.block_until_ready(run(h, g))
    t = time.perf_counter()
    jax.block_until_ready(run(h, g))
    return (time.perf_counter() - t) / reps


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--reps", type=int, default=200)
    p.add_argument("--out")
    args = p.parse_args()
    dev = jax.devices()[0]
    rows = []
    for what, batch, n in SHAPES:
        for how, fn in (("library", factor_solve), ("small_cholesky", small_factor_solve)):
            if how == "small_cholesky" and n > small_cholesky.MAX_N:
                continue
            s = time_it(batch, n, args.reps, fn)
            rows.append({"what": what, "how": how, "batch": batch, "n": n,
                         "us_per_factor_solve": 1e6 * s})  # fmt: skip
            print(f"{what:<20} {how:<15} batch {batch:>4} n {n:>3}: {1e6 * s:8.1f} us a "
                  "factor-and-solve", flush=True)  # fmt: skip
    if args.out:
        out = {"device": f"{dev.platform}:{dev.device_kind}", "date": time.strftime("%Y-%m-%d"),
               "rows": rows}  # fmt: skip
        json.dump(out, open(args.out, "w"), indent=2)


if __name__ == "__main__":
    main()
