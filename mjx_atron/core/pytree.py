"""A frozen dataclass that is a JAX pytree and has `.replace()` (flax.struct, without flax)."""

from __future__ import annotations

import dataclasses

import jax


def dataclass(cls):
    """Decorate a class as a frozen dataclass registered as a pytree; every field is a leaf."""
    cls = dataclasses.dataclass(frozen=True)(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    jax.tree_util.register_dataclass(cls, data_fields=names, meta_fields=[])
    cls.replace = lambda self, **changes: dataclasses.replace(self, **changes)
    return cls
