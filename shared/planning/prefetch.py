"""A software prefetch for numba kernels: ``prefetch(arr, i)`` asks the CPU to start loading
``arr[i]`` into the cache and returns at once.

Why: the wavefront's reads are random (a frontier neuron's row bounds, its synapses, their
targets' waves). On a map much larger than the last-level cache each is a trip to memory, and
the loop waits for it. Asking for the row of a neuron a few places ahead in the frontier lets
those trips overlap (kernels.spread; docs/measurements/planning.md, "Prefetching the frontier's
rows"). A prefetch changes no value and never faults, so the kernels compute exactly what they
computed without it.

Emitted as LLVM's ``llvm.prefetch`` intrinsic (read, high locality, data cache). numba's on-disk
cache of a kernel that uses it is keyed on the kernel's own file: after editing this one, clear
``shared/planning/__pycache__`` (or touch kernels.py) so that the kernels are compiled again.
"""

from __future__ import annotations

from llvmlite import binding as llvm_binding
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

# the intrinsic's name carries its pointer type: opaque pointers ("p0") since LLVM 15
_NAME = "llvm.prefetch.p0" if llvm_binding.llvm_version_info[0] >= 15 else "llvm.prefetch.p0i8"
_READ, _LOCALITY_HIGH, _DATA_CACHE = 0, 3, 1


@intrinsic
def prefetch(typingctx, arr, idx):  # noqa: ARG001 - numba's intrinsic signature
    """Prefetch ``arr[idx]`` (a 1-D array, an integer index) for reading; no bounds check: the
    address is only a hint."""
    if not isinstance(arr, types.Array) or arr.ndim != 1 or not isinstance(idx, types.Integer):
        return None
    sig = types.void(arr, idx)

    def codegen(context, builder, signature, args):
        aryty, idxty = signature.args
        ary = context.make_array(aryty)(context, builder, args[0])
        i = context.cast(builder, args[1], idxty, types.intp)
        ptr = builder.gep(ary.data, [i])
        i8p = ir.IntType(8).as_pointer()
        i32 = ir.IntType(32)
        fnty = ir.FunctionType(ir.VoidType(), [i8p, i32, i32, i32])
        fn = cgutils.get_or_insert_function(builder.module, fnty, _NAME)
        builder.call(fn, [builder.bitcast(ptr, i8p), ir.Constant(i32, _READ), ir.Constant(i32, _LOCALITY_HIGH),
                          ir.Constant(i32, _DATA_CACHE)])
        return context.get_dummy_value()

    return sig, codegen
