"""Jax persistent-cache keys for CPU programs that name the machine, not the devices."""

import hashlib
import inspect


def share_cpu_programs_between_devices() -> None:
    """One persistent-cache entry per program for all CPU devices, device counts and processes.

    Jax's cache key holds two things that differ between CPU devices running the same program:
    the device assignment (jax strips it on a GPU only) and the client's topology, which lists
    every device of the client with its process. So each of the CLI's CPU devices would compile
    every program anew, a 1-device process (the tests' references) would never load what a
    2-device one wrote, and process 1 of a CPU cluster would compile its own programs. Here the
    assignment is stripped as on a GPU, and a CPU topology is hashed without its device list:
    what stays is the target triple, CPU model and feature flags, so an executable is still
    loaded only where it was built for. Results are bit-identical whichever device or process
    compiled (tests/study/test_reliability.py, tests/study/test_distributed.py). The pinned jax
    0.11's private key functions are wrapped; if a later jax lacks them, programs compile per
    device again, which is slower, never wrong.
    """
    from jax._src import cache_key

    options = getattr(cache_key, "_hash_serialized_compile_options", None)
    if options is not None and not getattr(options, "shared_on_cpu", False):
        if "strip_device_assignment" in inspect.signature(options).parameters:

            def stripped(hash_obj, compile_options_obj, strip_device_assignment=False):
                return options(hash_obj, compile_options_obj, strip_device_assignment=True)

            stripped.shared_on_cpu = True
            cache_key._hash_serialized_compile_options = stripped

    accelerators = getattr(cache_key, "_hash_accelerator_config", None)
    if accelerators is not None and not getattr(accelerators, "shared_on_cpu", False):

        def machine_only(hash_obj, devices):
            machine = cpu_machine(list(devices.flat))
            if machine is None:
                return accelerators(hash_obj, devices)
            hash_obj.update(hashlib.sha256(machine).digest())

        machine_only.shared_on_cpu = True
        cache_key._hash_accelerator_config = machine_only


CPU_TOPOLOGY = b"type.googleapis.com/xla.CpuTopologyProto"


def cpu_machine(devices) -> bytes | None:
    """The devices' serialized topology less its device list, if they are CPUs (else None)."""
    if not devices or any(d.platform != "cpu" for d in devices):
        return None
    try:
        from jax._src.lib import xla_client

        return topology_without_devices(xla_client.get_topology_for_devices(devices).serialize())
    except Exception:  # any other layout: keep jax's own key
        return None


def topology_without_devices(serialized: bytes) -> bytes:
    """A PjRtTopologyDescriptionProto holding a CpuTopologyProto, with the latter's repeated
    `cpu_devices` (field 1) left out; the machine attributes and the outer fields stay.
    """
    kept, found = [], False
    for number, raw, payload in proto_fields(serialized):
        if number == 9 and payload is not None:  # google.protobuf.Any
            parts = {n: p for n, _, p in proto_fields(payload)}
            if parts.get(1) != CPU_TOPOLOGY or parts.get(2) is None:
                raise ValueError("not a CPU topology")
            kept += [r for n, r, _ in proto_fields(parts[2]) if n != 1]
            found = True
        else:
            kept.append(raw)
    if not found:
        raise ValueError("no topology in the description")
    return b"".join(kept)


def proto_fields(buf: bytes):
    """(field number, the field's raw bytes, payload of a length-delimited field or None) of
    one protocol-buffer message, in order (the wire format: varint tag, then the value).
    """

    def varint(i):
        value = shift = 0
        while True:
            byte = buf[i]
            value |= (byte & 0x7F) << shift
            i, shift = i + 1, shift + 7
            if byte < 0x80:
                return value, i

    i = 0
    while i < len(buf):
        start = i
        tag, i = varint(i)
        payload, wire = None, tag & 7
        if wire == 0:
            _, i = varint(i)
        elif wire == 1:
            i += 8
        elif wire == 2:
            length, i = varint(i)
            payload, i = buf[i : i + length], i + length
        elif wire == 5:
            i += 4
        else:
            raise ValueError(f"protobuf wire type {wire}")
        if i > len(buf):
            raise ValueError("truncated protobuf")
        yield tag >> 3, buf[start:i], payload
