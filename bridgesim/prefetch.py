"""A software prefetch for compiled code: ask the memory system for a line before it is read.

numba has no prefetch of its own; :func:`prefetch` emits LLVM's ``llvm.prefetch`` intrinsic
(a hint: it reads nothing into a variable, cannot fault, and changes no result), which the
backend lowers to the machine's prefetch instruction (``prefetcht0`` on x86-64, ``prfm`` on
AArch64) or drops where there is none.

Why the kernel wants it: the road profiles under the wheels (23 MB for the default deck)
do not stay in a core's cache, and each vehicle's reads of a traffic step wait for their
lines one vehicle after another (a fifth of the kernel's own samples in a profile, see
docs/performance.md). Prefetching every wheel's stretch for the whole deck first puts all
those misses in flight together, before the first vehicle's reads need them.
"""

from __future__ import annotations

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

#: llvm.prefetch arguments: read (0, not write), temporal locality 3 (keep in every cache
#: level: the line is read several times within the traffic step), data cache (1)
_READ, _LOCALITY, _DATA = 0, 3, 1


@intrinsic
def prefetch(typingctx, array, row, column):
    """Prefetch the cache line holding ``array[row, column]`` (a 2-D array; no bounds check,
    none needed: a prefetch of any address is harmless). Callable from numba code only."""
    if not isinstance(array, types.Array) or array.ndim != 2:
        return None

    def codegen(context, builder, signature, args):
        array_type = signature.args[0]
        view = context.make_array(array_type)(context, builder, args[0])
        address = cgutils.get_item_pointer2(
            context,
            builder,
            data=view.data,
            shape=cgutils.unpack_tuple(builder, view.shape),
            strides=cgutils.unpack_tuple(builder, view.strides),
            layout=array_type.layout,
            inds=[args[1], args[2]],
        )
        byte_pointer = ir.IntType(8).as_pointer()
        i32 = ir.IntType(32)
        # the intrinsic is overloaded on its pointer type: "p0i8" with typed pointers
        # (older llvmlite), "p0" with opaque ones; the type names itself either way
        name = "llvm.prefetch." + byte_pointer.intrinsic_name
        function = cgutils.get_or_insert_function(
            builder.module, ir.FunctionType(ir.VoidType(), [byte_pointer, i32, i32, i32]), name
        )
        builder.call(function, [builder.bitcast(address, byte_pointer), i32(_READ), i32(_LOCALITY), i32(_DATA)])
        return context.get_dummy_value()

    return types.void(array, types.intp, types.intp), codegen
