"""The CPU cache key's topology: the machine's attributes stay, the device list goes."""

import jax
import pytest
from jax._src.lib import xla_client

from mjx_atron.batch.cpu_cache_key import cpu_machine, proto_fields, topology_without_devices


def field(number: int, payload: bytes) -> bytes:
    assert number < 16 and len(payload) < 128  # one-byte tag and length suffice here
    return bytes([number << 3 | 2, len(payload)]) + payload


def varint_field(number: int, value: int) -> bytes:
    assert number < 16 and value < 128
    return bytes([number << 3, value])


def description(devices: list[bytes], machine: bytes) -> bytes:
    cpu = b"".join(field(1, d) for d in devices) + field(5, machine)
    any_ = field(1, b"type.googleapis.com/xla.CpuTopologyProto") + field(2, cpu)
    return varint_field(1, 7) + field(2, b"cpu") + field(9, any_)


def test_proto_fields_reads_varint_and_length_delimited_fields():
    buf = varint_field(1, 5) + field(2, b"abc") + bytes([3 << 3 | 5]) + b"\0\0\0\0"
    fields = list(proto_fields(buf))
    assert [(n, p) for n, _, p in fields] == [(1, None), (2, b"abc"), (3, None)]
    assert b"".join(raw for _, raw, _ in fields) == buf
    with pytest.raises(ValueError):
        list(proto_fields(field(2, b"abc")[:-1]))  # truncated


def test_the_device_list_is_left_out_and_the_machine_kept():
    one = description([b""], b"x86_64 znver2 +avx2")
    three = description([b"", varint_field(3, 1), varint_field(3, 2)], b"x86_64 znver2 +avx2")
    other = description([b""], b"x86_64 skylake +avx512f")
    assert topology_without_devices(one) == topology_without_devices(three)
    assert topology_without_devices(one) != topology_without_devices(other)
    assert b"+avx2" in topology_without_devices(one)
    with pytest.raises(ValueError):
        topology_without_devices(varint_field(1, 7) + field(2, b"cpu"))  # no topology at all


def test_this_machines_cpu_topology_is_read():
    devices = jax.devices("cpu")
    machine = cpu_machine(devices)
    serialized = xla_client.get_topology_for_devices(devices).serialize()
    assert machine is not None and 0 < len(machine) < len(serialized)
    assert cpu_machine([]) is None
