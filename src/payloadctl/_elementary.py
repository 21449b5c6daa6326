"""The project's own ``sin`` and ``exp``: branch-free, so that a loop over lanes of scenarios vectorises.

numba compiles ``math.sin`` and ``math.exp`` to calls of the C library, which LLVM cannot vectorise (llvmlite
from PyPI has no vector math library). The plants call :func:`sin` and the fuzzy basis :func:`exp` in every run,
single or batched, so a run gives the same result however it is called.

- ``sin``: fdlibm's polynomials (``__kernel_sin``, ``__kernel_cos`` on ``|y| <= pi/4``) after a three-part
  reduction by pi/2, with selects in place of branches. Against numpy it is at most 1 ulp off on (0, pi) and 2
  for ``|x| < 1e4`` (tested); the reduction holds for ``|x| < 2^20 pi/2`` (about 1.6e6 rad), far beyond any angle
  a run reaches before it is flagged as diverged.
- ``exp``: reduction by ln 2, a Taylor polynomial, the power of two built from its bits; at most 2 ulp from
  numpy on [-708, 709] (tested). Below -708 it returns exp(-708), about 3e-308, in place of a smaller or
  subnormal number.

Both are written for latency too (a single run waits for them in turn): about as fast from argument to result
as the C library's.
"""

from __future__ import annotations

import math

from llvmlite import ir
from numba.core import types
from numba.extending import intrinsic, overload

from ._jit import jit_inline

# fdlibm __kernel_sin / __kernel_cos coefficients (|y| <= pi/4), and pi/2 in three parts for the reduction
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11
_TWO_OVER_PI = 6.36619772367581382433e-01
_PIO2_1, _PIO2_2, _PIO2_2T = 1.57079632673412561417e00, 6.07710050630396597660e-11, 2.02226624879595063154e-21
_ROUND = 6755399441055744.0  # 1.5 * 2^52: (v + _ROUND) - _ROUND is v rounded to the nearest integer


def sin(x):
    """sin x (x in rad), without branches; at most 1 ulp from the C library on (0, pi), 2 for ``|x| < 1e4``.

    Written for latency as well as for vectorisation (a single run waits for four of them per RK4 step): the
    quadrant by the rounding constant, no ``floor``; the polynomials by Estrin's scheme. About 14 ns from
    argument to result on this machine, as the C library's ``sin``.

    This plain-Python body is what runs without JIT; compiled code runs :func:`_sin_code`, the same operations in
    the same order emitted as LLVM IR at the call site (numba's own inlining of this function cost about 0.4 s of
    compilation per call site, and the loops call it at a dozen).
    """
    k = (x * _TWO_OVER_PI + _ROUND) - _ROUND  # nearest multiple of pi/2 (NaN stays NaN)
    y = ((x - k * _PIO2_1) - k * _PIO2_2) - k * _PIO2_2T  # x - k pi/2, |y| <= pi/4
    z = y * y
    z2 = z * z
    z4 = z2 * z2
    ps = (_S1 + z * _S2) + z2 * (_S3 + z * _S4) + z4 * (_S5 + z * _S6)
    pc = (_C1 + z * _C2) + z2 * (_C3 + z * _C4) + z4 * (_C5 + z * _C6)
    s = y + (y * z) * ps
    c = 1.0 - (0.5 * z - z2 * pc)
    q = int(k) if abs(k) < 4e15 else 0  # quadrant (NaN and inf give a NaN y, whatever q is)
    v = c if (q & 1) else s
    return -v if (q & 2) else v


@intrinsic
def _sin_code(typingctx, x):
    """:func:`sin` as LLVM IR, operation by operation (the loop's fast-math flags, if any, apply to it too)."""
    if not isinstance(x, (types.Float, types.Integer)):
        return None

    def codegen(context, builder, signature, args):
        d = ir.DoubleType()
        v = context.cast(builder, args[0], signature.args[0], types.float64)

        def c(value):
            return ir.Constant(d, value)

        add, sub, mul = builder.fadd, builder.fsub, builder.fmul
        k = sub(add(mul(v, c(_TWO_OVER_PI)), c(_ROUND)), c(_ROUND))
        y = sub(sub(sub(v, mul(k, c(_PIO2_1))), mul(k, c(_PIO2_2))), mul(k, c(_PIO2_2T)))
        z = mul(y, y)
        z2 = mul(z, z)
        z4 = mul(z2, z2)

        def poly(a1, a2, a3, a4, a5, a6):  # (a1 + z a2) + z2 (a3 + z a4) + z4 (a5 + z a6), left to right
            first = add(c(a1), mul(z, c(a2)))
            second = mul(z2, add(c(a3), mul(z, c(a4))))
            return add(add(first, second), mul(z4, add(c(a5), mul(z, c(a6)))))

        ps = poly(_S1, _S2, _S3, _S4, _S5, _S6)
        pc = poly(_C1, _C2, _C3, _C4, _C5, _C6)
        s = add(y, mul(mul(y, z), ps))
        cs = sub(c(1.0), sub(mul(c(0.5), z), mul(z2, pc)))
        fabs = builder.module.declare_intrinsic("llvm.fabs", [d])
        i64 = ir.IntType(64)
        small = builder.fcmp_ordered("<", builder.call(fabs, [k]), c(4e15))
        q = builder.select(small, builder.fptosi(k, i64), ir.Constant(i64, 0))
        odd = builder.icmp_signed("!=", builder.and_(q, ir.Constant(i64, 1)), ir.Constant(i64, 0))
        w = builder.select(odd, cs, s)
        neg = builder.icmp_signed("!=", builder.and_(q, ir.Constant(i64, 2)), ir.Constant(i64, 0))
        return builder.select(neg, builder.fneg(w), w)

    return types.float64(x), codegen


@overload(sin, jit_options={"cache": True}, inline="always")  # type: ignore[typeddict-unknown-key]
def _sin_overload(x):
    return lambda x: _sin_code(x)


_LN2_HI, _LN2_LO, _INV_LN2 = 6.93147180369123816490e-01, 1.90821492927058770002e-10, 1.44269504088896338700e00
# Taylor coefficients 1/j!, j = 0..13: on |r| <= ln(2)/2 the remainder is below half an ulp
_E0, _E1, _E2, _E3, _E4, _E5, _E6 = (1.0 / math.factorial(j) for j in range(7))
_E7, _E8, _E9, _E10, _E11, _E12, _E13 = (1.0 / math.factorial(j) for j in range(7, 14))


def _pow2(k):
    """2.0 ** k for an integer ``-1022 <= k <= 1023`` (exact)."""
    return math.ldexp(1.0, k)


@intrinsic
def _pow2_bits(typingctx, k):
    if not isinstance(k, types.Integer):
        return None

    def codegen(context, builder, signature, args):
        biased = builder.add(args[0], ir.Constant(ir.IntType(64), 1023))
        return builder.bitcast(builder.shl(biased, ir.Constant(ir.IntType(64), 52)), ir.DoubleType())

    return types.float64(types.int64), codegen


@overload(_pow2, jit_options={"cache": True})  # type: ignore[typeddict-unknown-key]
def _pow2_overload(k):
    return lambda k: _pow2_bits(k)  # the exponent field set directly: a shift and a bit cast, which vectorise


@jit_inline
def exp(x):
    """e^x, without branches; at most 2 ulp from the C library on [-708, 709] (``x`` is clamped to that range).

    ``x = k ln 2 + r`` (two-part ln 2), ``e^r`` by its Taylor polynomial of degree 13 in Estrin's scheme, and
    ``2^k`` from its bits: about 12 ns from argument to result on this machine.
    """
    x = min(max(x, -708.0), 709.0)  # NaN stays NaN
    k = (x * _INV_LN2 + _ROUND) - _ROUND
    r = (x - k * _LN2_HI) - k * _LN2_LO
    r2 = r * r
    r4 = r2 * r2
    r8 = r4 * r4
    b0 = (_E0 + r * _E1) + r2 * (_E2 + r * _E3)
    b1 = (_E4 + r * _E5) + r2 * (_E6 + r * _E7)
    b2 = (_E8 + r * _E9) + r2 * (_E10 + r * _E11)
    p = (b0 + r4 * b1) + r8 * (b2 + r4 * (_E12 + r * _E13))
    q = int(k) if abs(k) <= 1023.0 else 0  # NaN gives a NaN p, whatever q is
    return p * _pow2(q)
