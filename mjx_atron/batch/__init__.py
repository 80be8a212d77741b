"""The batched runner: the one jit/vmap entry, compiled programs, caches, clusters."""
