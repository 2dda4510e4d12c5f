"""Calls into Chipmunk from compiled kernels, by address, so that a whole world step is one compiled call.

pymunk's library is a cffi module, which numba cannot call, and a ctypes function pointer would be baked
into the machine code as a constant, which keeps a kernel from being cached on disk. Here a C function's
address arrives as a plain integer at run time (``address``), and a small intrinsic turns it into a call.
Only the signatures the world needs are here; each is checked against cffi's declaration when the
addresses are taken (``chipmunk_function``), so a pymunk that changed one fails at once, not in a call.
"""

from __future__ import annotations

import sys

import pymunk.batch as pb
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

_VOID_P = ir.IntType(8).as_pointer()

# cffi's spelling of each signature the intrinsics below call.
SPACE_DOUBLE = "void(*)(struct cpSpace *, double)"
BODY_DOUBLE = "void(*)(struct cpBody *, double)"
BODY_VECT = "void(*)(struct cpBody *, struct cpVect)"
GET_BODY_VECT = "struct cpVect(*)(struct cpBody *)"
GET_BODY_DOUBLE = "double(*)(struct cpBody *)"
EACH_ARBITER = "void(*)(struct cpSpace *, void(*)(struct cpArbiter *, void *), void *)"
SHAPE_FILTER = "void(*)(struct cpShape *, struct cpShapeFilter)"
ARBITER_VISITOR = "void(*)(struct cpArbiter *, void *)"


def address(cdata) -> int:
    """The address of a cffi pointer as an integer."""
    return int(pb.ffi.cast("uintptr_t", cdata))


def chipmunk_function(name: str, signature: str) -> int:
    """The address of one of pymunk's C functions, after checking it has the signature the kernels assume."""
    fn = pb.ffi.addressof(pb.lib, name)
    declared = pb.ffi.getctype(pb.ffi.typeof(fn))
    if declared != signature:
        raise RuntimeError(f"pymunk's {name} is {declared}, the world's kernels call it as {signature}")
    return address(fn)


@intrinsic
def call_ptr_double(typingctx, fn, ptr, x):
    """``fn(ptr, x)`` for a C function ``void(T *, double)``: cpSpaceStep, cpBodySetAngularVelocity."""
    sig = types.void(types.int64, types.int64, types.float64)

    def codegen(context, builder, signature, args):
        f, p, d = args
        fnty = ir.FunctionType(ir.VoidType(), [_VOID_P, ir.DoubleType()])
        builder.call(builder.inttoptr(f, fnty.as_pointer()), [builder.inttoptr(p, _VOID_P), d])
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def call_ptr_vect(typingctx, fn, ptr, x, y):
    """``fn(ptr, cpv(x, y))`` for a C function ``void(T *, cpVect)``: cpBodySetVelocity, cpBodySetPosition.

    A cpVect (two doubles) passed by value travels as two doubles in both the x86-64 and the AArch64
    calling conventions, which is how it is declared here.
    """
    sig = types.void(types.int64, types.int64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        f, p, a, b = args
        fnty = ir.FunctionType(ir.VoidType(), [_VOID_P, ir.DoubleType(), ir.DoubleType()])
        builder.call(builder.inttoptr(f, fnty.as_pointer()), [builder.inttoptr(p, _VOID_P), a, b])
        return context.get_dummy_value()

    return sig, codegen


def shape_filter_words(f) -> tuple[int, int]:
    """A pymunk ``ShapeFilter`` as the two 64-bit words of Chipmunk's cpShapeFilter (for ``call_ptr_filter``),
    each as the int64 with its bits: the group, then categories in the low half and mask in the high half."""
    ffi = pb.ffi
    layout = (
        ffi.sizeof("cpShapeFilter"),
        ffi.offsetof("cpShapeFilter", "group"),
        ffi.offsetof("cpShapeFilter", "categories"),
        ffi.offsetof("cpShapeFilter", "mask"),
    )
    if layout != (16, 0, 8, 12) or sys.byteorder != "little":
        raise RuntimeError(
            f"cpShapeFilter is laid out as {layout} ({sys.byteorder}-endian); "
            "the world's kernels pass it as two little-endian words (16, 0, 8, 12)"
        )
    return _signed(int(f.group)), _signed(int(f.categories) | int(f.mask) << 32)


def _signed(word: int) -> int:
    """A 64-bit word as the int64 that holds the same bits."""
    return word - (1 << 64) if word >= 1 << 63 else word


@intrinsic
def call_ptr_filter(typingctx, fn, ptr, group, bits):
    """``fn(ptr, filter)`` for cpShapeSetFilter, the filter as the two words of ``shape_filter_words``.

    A 16-byte struct of integers passed by value travels as two integer registers in both the x86-64 and
    the AArch64 calling conventions, which is how it is declared here.
    """
    sig = types.void(types.int64, types.int64, types.int64, types.int64)

    def codegen(context, builder, signature, args):
        f, p, a, b = args
        word = ir.IntType(64)
        fnty = ir.FunctionType(ir.VoidType(), [_VOID_P, word, word])
        builder.call(builder.inttoptr(f, fnty.as_pointer()), [builder.inttoptr(p, _VOID_P), a, b])
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def call_ptr_get_double(typingctx, fn, ptr):
    """``fn(ptr)`` for a C function ``double(T *)``: cpBodyGetAngle."""
    sig = types.float64(types.int64, types.int64)

    def codegen(context, builder, signature, args):
        f, p = args
        fnty = ir.FunctionType(ir.DoubleType(), [_VOID_P])
        return builder.call(builder.inttoptr(f, fnty.as_pointer()), [builder.inttoptr(p, _VOID_P)])

    return sig, codegen


@intrinsic
def call_ptr_get_vect(typingctx, fn, ptr):
    """``fn(ptr)`` as (x, y) for a C function ``cpVect(T *)``: cpBodyGetPosition, cpBodyGetRotation.

    A cpVect returned by value comes back in two float registers in both the x86-64 and the AArch64
    calling conventions, which is how LLVM returns a struct of two doubles.
    """
    sig = types.UniTuple(types.float64, 2)(types.int64, types.int64)

    def codegen(context, builder, signature, args):
        f, p = args
        vect = ir.LiteralStructType([ir.DoubleType(), ir.DoubleType()])
        fnty = ir.FunctionType(vect, [_VOID_P])
        v = builder.call(builder.inttoptr(f, fnty.as_pointer()), [builder.inttoptr(p, _VOID_P)])
        return context.make_tuple(
            builder, signature.return_type, [builder.extract_value(v, 0), builder.extract_value(v, 1)]
        )

    return sig, codegen


@intrinsic
def call_space_visit(typingctx, fn, space, visitor, data):
    """``fn(space, visitor, data)`` for cpSpaceEachCachedArbiter."""
    sig = types.void(types.int64, types.int64, types.int64, types.int64)

    def codegen(context, builder, signature, args):
        f, p, v, d = args
        visitor_ty = ir.FunctionType(ir.VoidType(), [_VOID_P, _VOID_P]).as_pointer()
        fnty = ir.FunctionType(ir.VoidType(), [_VOID_P, visitor_ty, _VOID_P])
        builder.call(
            builder.inttoptr(f, fnty.as_pointer()),
            [builder.inttoptr(p, _VOID_P), builder.inttoptr(v, visitor_ty), builder.inttoptr(d, _VOID_P)],
        )
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def int64_pointer(typingctx, addr):
    """An address as a typed pointer, for ``numba.carray`` over memory that C owns."""
    sig = types.CPointer(types.int64)(types.int64)

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], ir.IntType(64).as_pointer())

    return sig, codegen
