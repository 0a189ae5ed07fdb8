"""Lanes of a batch spread over devices: each device runs its share of the lanes as one batch.

:func:`jaxpne.search.jax.kernel.search_batch` runs ``B`` lanes (``lax.map`` on CPU, ``vmap`` elsewhere)
on one device. Here the lanes' leading axis is split over a 1-D mesh ``("lanes",)`` of ``n``
devices with ``shard_map``: device ``d`` gets lanes ``d * B/n .. (d + 1) * B/n - 1`` and runs
``search_batch`` on them, unchanged; the task arrays are replicated. Lanes never communicate, so
no collective is needed and each lane's result is bit-identical to its unsharded run.

``B`` is padded up to a multiple of ``n`` by repeating the last lane; the padding lanes' results
are dropped. On CPU, several host devices exist only if requested before JAX starts
(``XLA_FLAGS=--xla_force_host_platform_device_count=N`` or ``jax.config.update("jax_num_cpu_devices",
N)``); on a machine with several GPUs the same code spreads the lanes over them.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import partial

import jax
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

from jaxpne.search.jax.expansion import LaneParams, TaskArrays
from jaxpne.search.jax.kernel import search_batch
from jaxpne.search.jax.spec import KernelSpec

AXIS = "lanes"


def lane_devices(devices: int | Sequence | None = None) -> list:
    """The devices to spread lanes over: all JAX sees (``None``), the first ``n`` (an int), or a list."""
    available = jax.devices()
    if devices is None:
        return list(available)
    if isinstance(devices, int):
        if not 1 <= devices <= len(available):
            raise ValueError(f"devices must be in [1, {len(available)}] (devices JAX sees), got {devices}")
        return list(available[:devices])
    chosen = list(devices)
    if not chosen:
        raise ValueError("devices: an empty list")
    return chosen


def lane_mesh(devices: Sequence) -> Mesh:
    return Mesh(np.asarray(devices), (AXIS,))


def pad_lanes(lanes: LaneParams, multiple: int) -> LaneParams:
    """Repeat the last lane until the batch size is a multiple of ``multiple`` (host arrays)."""
    b = lanes.beta.shape[0]
    extra = -b % multiple
    if extra == 0:
        return lanes
    return LaneParams(*(np.concatenate([x, np.repeat(x[-1:], extra, axis=0)]) for x in lanes))


def compile_sharded(task_arrays: TaskArrays, lanes: LaneParams, spec: KernelSpec, mesh: Mesh):
    """AOT-compiled ``search_batch`` whose lanes are split over ``mesh`` (``lanes`` already padded)."""
    batch = partial(search_batch, spec=spec)
    sharded = jax.shard_map(batch, mesh=mesh, in_specs=(PartitionSpec(), PartitionSpec(AXIS)),
                            out_specs=PartitionSpec(AXIS), check_vma=False)
    task_in, lanes_in = placements(mesh)
    return jax.jit(sharded, in_shardings=(task_in, lanes_in)).lower(task_arrays, lanes).compile()


def placements(mesh: Mesh) -> tuple[NamedSharding, NamedSharding]:
    """(task arrays: replicated on every device, lanes: split along their leading axis)."""
    return NamedSharding(mesh, PartitionSpec()), NamedSharding(mesh, PartitionSpec(AXIS))


def place(task_arrays: TaskArrays, lanes: LaneParams, mesh: Mesh):
    """Put the task on every device and each device's lanes on it, before the timed call."""
    task_in, lanes_in = placements(mesh)
    return jax.device_put(task_arrays, task_in), jax.device_put(lanes, lanes_in)
