"""Zero-copy evaluation of a CasADi function on preallocated NumPy arrays.

Calling a ``casadi.Function`` from Python converts every argument to a ``DM`` and every
result back to NumPy, about 10-25 us per array; for the MPC's eight inputs and seven
outputs that was a fifth of a whole batched solve.  :class:`Workspace` instead binds
one C-contiguous NumPy array to each input and output once (``Function.buffer``), so a
call only writes the inputs in place and runs the function (about 0.3 us of overhead).

Layout: a function whose input ``i`` has ``k`` nonzeros per column and ``c`` columns (a
``Function.map`` over ``c`` robots) gets an input array of shape ``(c, k)``; row ``j`` is
column ``j`` (CasADi stores matrices column by column).  Outputs alike.

A workspace, and so an MPC, must not be called from two threads at once (use one MPC
per thread); it pickles as its function and gets fresh arrays when unpickled.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from numpy.typing import NDArray

__all__ = ["Workspace"]


def _column_arrays(
    sizes: list[tuple[int, int]],
) -> tuple[NDArray[np.float64], list[NDArray[np.float64]]]:
    """One C-contiguous ``(columns, rows)`` array per ``(rows, columns)`` shape.

    All of them are consecutive views of one flat buffer (returned first), so that one
    check covers them all (e.g. that every output is finite).
    """
    buffer = np.zeros(sum(rows * columns for rows, columns in sizes))
    arrays, start = [], 0
    for rows, columns in sizes:
        arrays.append(buffer[start : start + rows * columns].reshape(columns, rows))
        start += rows * columns
    return buffer, arrays


def _checked(
    arrays: list[NDArray[np.float64]], sizes: list[tuple[int, int]]
) -> list[NDArray[np.float64]]:
    """Return the caller's arrays if each is C-contiguous float64 of shape ``(columns, rows)``."""
    if len(arrays) != len(sizes):
        raise ValueError(f"arrays must hold {len(sizes)} arrays, got {len(arrays)}")
    for array, (rows, columns) in zip(arrays, sizes, strict=True):
        if (
            array.shape != (columns, rows)
            or array.dtype != np.float64
            or not array.flags.c_contiguous
        ):
            raise ValueError(
                f"arrays must be C-contiguous float64 arrays of shape {(columns, rows)}, "
                f"got {array.dtype} {array.shape}"
            )
    return arrays


class Workspace:
    """A CasADi function bound to preallocated input and output arrays.

    Parameters
    ----------
    function : casadi.Function
        A function with dense inputs and outputs (sparse ones are stored as their
        nonzeros and then need the caller's care; none of this package's are sparse).
    arrays : tuple of two lists of ndarray, optional
        Bind these ``(inputs, outputs)`` arrays (C-contiguous, shaped as below) instead of
        new ones; ``output_buffer`` is then empty.

    Attributes
    ----------
    inputs : list of ndarray
        One ``(columns, rows)`` array per input; write the arguments into these.
    outputs : list of ndarray
        One ``(columns, rows)`` array per output; read (and copy) the results from these.
    output_buffer : ndarray
        The flat array the outputs are consecutive views of.
    """

    def __init__(
        self,
        function: ca.Function,
        arrays: tuple[list[NDArray[np.float64]], list[NDArray[np.float64]]] | None = None,
    ) -> None:
        for i in range(function.n_in()):
            if not function.sparsity_in(i).is_dense():
                raise ValueError(f"Workspace needs dense inputs; input {i} of {function} is not")
        for i in range(function.n_out()):
            if not function.sparsity_out(i).is_dense():
                raise ValueError(f"Workspace needs dense outputs; output {i} of {function} is not")
        self.function = function
        in_sizes = [function.size_in(i) for i in range(function.n_in())]
        out_sizes = [function.size_out(i) for i in range(function.n_out())]
        if arrays is None:
            _, self.inputs = _column_arrays(in_sizes)
            self.output_buffer, self.outputs = _column_arrays(out_sizes)
        else:  # the caller's arrays (mpc.threads: row blocks of a larger batch's arrays)
            self.inputs, self.outputs = (
                _checked(arrays[0], in_sizes),
                _checked(arrays[1], out_sizes),
            )
            self.output_buffer = np.empty(0)  # (no one flat buffer: the caller has it)
        self._buffer, self._evaluate = function.buffer()
        for i, array in enumerate(self.inputs):
            self._buffer.set_arg(i, memoryview(array))
        for i, array in enumerate(self.outputs):
            self._buffer.set_res(i, memoryview(array))

    def __reduce__(self) -> tuple[type[Workspace], tuple[ca.Function]]:
        """Pickle as the function alone; unpickling binds fresh arrays."""
        return (Workspace, (self.function,))

    def __call__(self) -> bool:
        """Evaluate on the current inputs; return True on success.

        False means the evaluation failed: CasADi's return code was nonzero, or the
        evaluation raised any exception (``RuntimeError`` from a failed solver, but also
        ``ValueError``, ``MemoryError``, ... from CasADi or a Python callback inside it); the
        outputs are then undefined.  ``KeyboardInterrupt`` and ``SystemExit`` propagate.
        """
        try:
            self._evaluate()
            return self._buffer.ret() == 0
        except Exception:  # a solver failure must never escape a robot's command path
            return False

    def stats(self) -> dict[str, object]:
        """Statistics of the last evaluation (e.g. the inner solver's ``iter_count``).

        Empty where CasADi records none (mapped and compiled functions).
        """
        try:
            return dict(self._buffer.stats())
        except Exception:
            return {}
