"""The info dict of a core, built by one generated function per plan: one dict display, no loop over the entries.

``AttitudeCore._plan_info`` lists ``(key, array, first index, width, kind)`` per entry; ``InfoBuilder`` turns that
plan into functions whose bodies are the plan written out (``{"time": v[2], "sigma_BR": g[8:11], ...}``), so
a step's info costs one gather of the values it reads and one dict display instead of a Python loop over the entries:

* ``single(y, x, index)``: spacecraft ``index``'s values (floats, bools, 1-D arrays: views of one fresh gather
  (``take``) of the rows of ``y`` the plan reads, floats first, and one of the columns of ``x``);
* ``bind_one(y, x)``: ``single(y, x, 0)`` of a core with N = 1 as a function of no arguments that reads flat views
  of the two arrays (the single env's step);
* ``batch(y, x)``: arrays with leading dimension N, views of one snapshot of only the output rows the plan reads
  (the navigation rows of a run without a navigation option, the task's and the actuator's internal rows are
  not copied), and a C-contiguous copy (``np.take``) of each state entry's columns;
* ``masked(y, x, mask)``: ``batch`` followed by the vector env's ``_key`` entries, each the one array ``mask``.

The values are the same as an entry-by-entry build: the same numbers, dtypes, shapes and strides.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from attitude_gym.envs.layout import FLAG, FLOAT

__all__ = ["InfoBuilder"]


class InfoBuilder:
    """The generated ``single``, ``bind_one``, ``batch`` and ``masked`` info functions of one plan (``AttitudeCore._plan_info``)."""

    def __init__(self, plan: Sequence[tuple[str, str, int, int, str]]) -> None:
        self.plan = plan
        rows = sorted({r for _, array, k, w, _ in plan if array == "y" for r in range(k, k + w)})
        new = {r: i for i, r in enumerate(rows)}  # row of y -> row of the snapshot
        self.rows = np.array(rows, dtype=np.intp)
        single, batch, masks = [], [], []
        x_cols: dict[int, np.ndarray] = {}  # first state column of an x entry -> its columns
        scalars = [(k, kind) for _, array, k, _, kind in plan if kind in (FLOAT, FLAG)]
        gather = [k for k, _ in scalars]  # the rows of y the single info gathers: the numbers first, then the vectors
        x_gather: list[int] = []  # the columns of x it gathers
        for key, array, k, w, kind in plan:
            name = repr(key)
            masks.append(f"{'_' + key!r}: mask")
            if kind in (FLOAT, FLAG):
                value = f"v[{gather.index(k)}]"
                single.append(f"{name}: {value}" if kind == FLOAT else f"{name}: {value} > 0.0")
                batch.append(f"{name}: s[{new[k]}]" if kind == FLOAT else f"{name}: s[{new[k]}] > 0.0")
            elif array == "y":  # the declared blocks are contiguous rows, so their snapshot rows are too
                single.append(f"{name}: g[{len(gather)}:{len(gather) + w}]")
                gather.extend(range(k, k + w))
                batch.append(f"{name}: s[{new[k]}:{new[k] + w}].T")
            else:
                single.append(f"{name}: gx[{len(x_gather)}:{len(x_gather) + w}]")
                x_gather.extend(range(k, k + w))
                batch.append(f"{name}: take(x, x_cols[{k}], axis=1)")  # a C-contiguous copy, 3x faster than x[:, k:k+w].copy()
                x_cols[k] = np.arange(k, k + w)
        scalars_of = f"g[:{len(scalars)}].tolist()"
        source = (
            "def single(y, x, index):\n"
            "    g = y[:, index].take(gather)\n"
            f"    v = {scalars_of}\n"
            "    gx = x[index].take(x_gather)\n"
            f"    return {{{', '.join(single)}}}\n"
            "def bind_one(y_flat, x_flat):\n"
            "    def one():\n"
            "        g = y_flat[gather]\n"
            f"        v = {scalars_of}\n"
            "        gx = x_flat[x_gather]\n"
            f"        return {{{', '.join(single)}}}\n"
            "    return one\n"
            "def batch(y, x):\n"
            "    s = y[rows]\n"
            f"    return {{{', '.join(batch)}}}\n"
            "def masked(y, x, mask):\n"
            "    s = y[rows]\n"
            f"    return {{{', '.join(batch + masks)}}}\n"
        )
        namespace: dict[str, Any] = {
            "rows": self.rows,
            "x_cols": x_cols,
            "take": np.take,
            "gather": np.array(gather, dtype=np.intp),
            "x_gather": np.array(x_gather, dtype=np.intp),
        }
        exec(compile(source, f"<info plan of {len(plan)} entries>", "exec"), namespace)
        self.single: Callable[[Any, Any, int], dict[str, Any]] = namespace["single"]
        self._bind_one: Callable[[Any, Any], Callable[[], dict[str, Any]]] = namespace["bind_one"]
        self.batch: Callable[[Any, Any], dict[str, Any]] = namespace["batch"]
        self.masked: Callable[[Any, Any, Any], dict[str, Any]] = namespace["masked"]

    def bind_one(self, y: np.ndarray, x: np.ndarray) -> Callable[[], dict[str, Any]]:
        """``lambda: single(y, x, 0)`` of a core with N = 1 (the single env's step), reading ``y`` and ``x`` as flat views."""
        if not (y.ndim == 2 and y.shape[1] == 1 and x.ndim == 2 and x.shape[0] == 1 and y.flags.c_contiguous and x.flags.c_contiguous):
            raise ValueError(f"bind_one reads the arrays of one spacecraft, C-contiguous; got y {y.shape}, x {x.shape}.")
        return self._bind_one(y.reshape(-1), x.reshape(-1))  # views: the values of the step that calls it

    def __reduce__(self) -> tuple[type[InfoBuilder], tuple[Any]]:
        """Pickled (and deep-copied) as its plan; the functions are generated again."""
        return (InfoBuilder, (self.plan,))
