"""Generate ``_generated_model.py``: the Lagrangian terms of (2.16) as flat scalar code.

The kinematics of :mod:`tiltrotor_drake.model.dynamics` are evaluated on SymPy symbols; the
terms of the equations of motion are then formed symbolically, not typed in:

* M(q) = Σᵢ mᵢ J_vᵢᵀ J_vᵢ + J_ωᵢᵀ Iᵢ J_ωᵢ (kinetic energy (2.17));
* C(q, q̇)·q̇ = Σᵢ mᵢ J_vᵢᵀ (J̇_vᵢ q̇) + J_ωᵢᵀ (Iᵢ J̇_ωᵢ q̇ + ωᵢ × Iᵢ ωᵢ), with
  J̇ q̇ = Σ_k ∂(J q̇)/∂q_k · q̇_k. This is identical to the Christoffel form of (2.36)
  (Kane's form of the Lagrange equations) and is checked against it numerically;
* G(q) = ∂P/∂q (2.42); B(q) of (2.51).

Common subexpressions are eliminated and each sin/cos is evaluated once, so the
generated function is straight-line arithmetic: fast on floats, and valid for any
scalar type that has +, −, × (AutoDiffXd, symbolic.Expression) given its sin and cos.

Two files are written: ``_generated_model.py`` (generic: any scalar type, used for
AutoDiffXd and Expression) and ``_generated_model_float.py`` (the same statements
compiled by numba for floats, plus the state derivative with a Cholesky solve).
Run ``python -m tiltrotor_drake.model.codegen`` to regenerate; a test checks that the
committed files equal a fresh generation.
"""

from __future__ import annotations

import pathlib
import sys

import numpy as np
import sympy

from tiltrotor_drake.model.dynamics import NQ, NU, Trig, body_jacobians, input_matrix, mass_matrix_from_jacobians
from tiltrotor_drake.model.params import COORDINATE_NAMES, PARAMETER_VECTOR_NAMES

GENERATED_PATH = pathlib.Path(__file__).with_name("_generated_model.py")
GENERATED_FLOAT_PATH = pathlib.Path(__file__).with_name("_generated_model_float.py")
ANGLES = range(3, NQ)  # φ … γ₂


def _symbols():
    q = sympy.symbols([f"q_{n}" for n in COORDINATE_NAMES], real=True)
    qd = sympy.symbols([f"qd_{n}" for n in COORDINATE_NAMES], real=True)
    p = sympy.symbols([f"p_{n}" for n in PARAMETER_VECTOR_NAMES], real=True)
    return list(q), list(qd), list(p)


def _to_sympy(a):
    return sympy.Matrix(np.asarray(a, dtype=object).tolist())


def derive():
    """Symbolic (M, C·q̇, G, B) as SymPy matrices, with sin/cos of each angle as symbols."""
    q, qd, p = _symbols()
    trig = Trig(sympy.sin, sympy.cos)
    jac = body_jacobians(q, p, trig)
    qd_vec = sympy.Matrix(qd)
    M = _to_sympy(mass_matrix_from_jacobians(jac, p))
    masses = p[0:4]
    bias = sympy.zeros(NQ, 1)
    for i in range(4):
        Jv, Jw = _to_sympy(jac.linear[i]), _to_sympy(jac.angular[i])
        xx, yy, zz, xy, xz, yz = p[13 + 6 * i : 19 + 6 * i]
        inertia = sympy.Matrix([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
        v, w = Jv * qd_vec, Jw * qd_vec
        a_bias = sum((v.diff(q[k]) * qd[k] for k in range(NQ)), sympy.zeros(3, 1))
        alpha_bias = sum((w.diff(q[k]) * qd[k] for k in range(NQ)), sympy.zeros(3, 1))
        Iw = inertia * w
        bias += masses[i] * Jv.T * a_bias + Jw.T * (inertia * alpha_bias + w.cross(Iw))
    height = sum(masses[i] * jac.position[i][2] for i in range(4))
    potential = p[40] * height
    G = sympy.Matrix([sympy.diff(potential, q[k]) for k in range(NQ)])
    B = _to_sympy(input_matrix(q, p, trig))
    # sin/cos of each angle become plain symbols evaluated once.
    subs = {}
    for k in ANGLES:
        subs[sympy.sin(q[k])] = sympy.Symbol(f"s_{COORDINATE_NAMES[k]}", real=True)
        subs[sympy.cos(q[k])] = sympy.Symbol(f"c_{COORDINATE_NAMES[k]}", real=True)
    return [m.xreplace(subs) for m in (M, bias, G, B)]


class _Printer(sympy.printing.str.StrPrinter):
    def _print_Pow(self, expr):
        base, exp = expr.as_base_exp()
        if exp.is_Integer and 1 < int(exp) <= 4:
            b = self.parenthesize(base, sympy.printing.precedence.PRECEDENCE["Mul"] + 1)
            return "*".join([b] * int(exp))
        if exp == -1:
            return f"1.0/{self.parenthesize(base, sympy.printing.precedence.PRECEDENCE['Pow'])}"
        raise ValueError(f"unexpected power in generated model: {expr}")

    def _print_Rational(self, expr):
        return repr(float(expr))

    def _print_Integer(self, expr):
        return str(int(expr))


def _terms_code():
    """The straight-line statements shared by every generated function, and the output expressions.

    Returns ``(statements, m_full, bias, g, b)``: the statements up to the upper triangle of M
    (``m_i_j``), the row-major names of the full M, and the printed C·q̇, G and B entries.
    """
    M, bias, G, B = derive()
    # M is symmetric: emit the upper triangle once.
    upper = [(i, j) for i in range(NQ) for j in range(i, NQ)]
    outputs = [M[i, j] for i, j in upper] + list(bias) + list(G) + list(B)
    replacements, reduced = sympy.cse(outputs, symbols=sympy.numbered_symbols("t"), optimizations="basic")
    pr = _Printer()
    nm = len(upper)
    m_exprs = reduced[:nm]
    bias_exprs = reduced[nm : nm + NQ]
    g_exprs = reduced[nm + NQ : nm + 2 * NQ]
    b_exprs = reduced[nm + 2 * NQ :]
    lines = [
        "    (" + ", ".join(f"q_{n}" for n in COORDINATE_NAMES) + ",) = q",
        "    (" + ", ".join(f"qd_{n}" for n in COORDINATE_NAMES) + ",) = qd",
        "    (" + ", ".join(f"p_{n}" for n in PARAMETER_VECTOR_NAMES) + ",) = p",
    ]
    for k in ANGLES:
        n = COORDINATE_NAMES[k]
        lines.append(f"    s_{n} = sin(q_{n})")
        lines.append(f"    c_{n} = cos(q_{n})")
    for sym, expr in replacements:
        lines.append(f"    {sym} = {pr.doprint(expr)}")
    m_names = {}
    for (i, j), expr in zip(upper, m_exprs):
        name = f"m_{i}_{j}"
        m_names[(i, j)] = name
        lines.append(f"    {name} = {pr.doprint(expr)}")
    full = [m_names[(min(i, j), max(i, j))] for i in range(NQ) for j in range(NQ)]
    return (lines, full, [pr.doprint(e) for e in bias_exprs], [pr.doprint(e) for e in g_exprs],
            [pr.doprint(e) for e in b_exprs])


def _body_lines(terms=None) -> list[str]:
    """Straight-line statements computing lists ``M``, ``Cqd``, ``G``, ``B``."""
    lines, full, bias, g, b = terms if terms is not None else _terms_code()
    return lines + [
        "    M = [" + ", ".join(full) + "]",
        "    Cqd = [" + ", ".join(bias) + "]",
        "    G = [" + ", ".join(g) + "]",
        "    B = [" + ", ".join(b) + "]",
    ]


def _terms_into_lines(terms) -> list[str]:
    """The body of ``terms_into``: the statements, then M (full), C·q̇, G and B stored into the caller's arrays
    (no list and no temporary array per term; ``model_terms`` and ``derivative_into`` both call it)."""
    lines, full, bias, g, b = terms
    out = list(lines)
    out += [f"    M[{i}, {j}] = {full[NQ * i + j]}" for i in range(NQ) for j in range(NQ)]
    out += [f"    Cqd[{i}] = {e}" for i, e in enumerate(bias)]
    out += [f"    G[{i}] = {e}" for i, e in enumerate(g)]
    out += [f"    B[{i}, {j}] = {b[NU * i + j]}" for i in range(NQ) for j in range(NU)]
    return out


_HEADER = '''"""Generated by tiltrotor_drake.model.codegen from tiltrotor_drake.model.dynamics: do not edit.

{doc}
"""

# ruff: noqa
'''

_FLOAT_TAIL = '''

@njit(cache=True)
def state_derivative(x, u, f_ext, p, mu):
    """ẋ = (q̇, M⁻¹(B u + F_ext − C q̇ − μ q̇ − G)) for float arrays (Cholesky solve)."""
    out = np.empty(20)
    if derivative_into(x, u, f_ext, p, mu, out) != 0:
        raise ValueError("mass matrix is not positive definite (non-finite state?)")
    return out


@njit(cache=True)
def checked_state_derivative(x, u, f_ext, p, mu, out):
    """state_derivative written into ``out`` (20), with the plant's finiteness checks in the same call.

    Returns 1 when the sum of x, u and F_ext is not finite (``out`` untouched), 2 when the
    derivative's sum is not finite, 3 when the mass matrix is not positive definite, else 0.
    """
    s = 0.0
    for v in x:
        s += v
    for v in u:
        s += v
    for v in f_ext:
        s += v
    if not math.isfinite(s):
        return 1
    if derivative_into(x, u, f_ext, p, mu, out) != 0:
        return 3
    s = 0.0
    for i in range(20):
        s += out[i]
    return 0 if math.isfinite(s) else 2
'''

_TERMS_HEAD = '''

@njit(cache=True)
def terms_into(q, qd, p, M, Cqd, G, B):
    """M(q) (10, 10), C(q, q̇)·q̇ (10), G(q) (10) and B(q) (10, 4) of (2.55) written into the given arrays."""
    sin = math.sin
    cos = math.cos
'''

_MODEL_TERMS = '''

@njit(cache=True)
def model_terms(q, qd, p):
    """(M, C·q̇, G, B) as new float arrays (:func:`terms_into`)."""
    M, Cqd, G, B = np.empty((10, 10)), np.empty(10), np.empty(10), np.empty((10, 4))
    terms_into(q, qd, p, M, Cqd, G, B)
    return M, Cqd, G, B
'''

_DERIVATIVE = '''

@njit(cache=True)
def derivative_into(x, u, f_ext, p, mu, out):
    """ẋ of (2.55) into ``out`` (20); 0, or 3 if M is not positive definite.

    The terms come from :func:`terms_into` into arrays of this call; the right-hand side is
    B·u + F_ext − C q̇ − μ q̇ − G, M is factored by Cholesky in place (L Lᵀ), then L y = rhs and Lᵀ q̈ = y.
    """
    q = x[:10]
    qd = x[10:]
    L, Cqd, G, B = np.empty((10, 10)), np.empty(10), np.empty(10), np.empty((10, 4))
    terms_into(q, qd, p, L, Cqd, G, B)
    rhs = np.empty(10)
    for i in range(10):
        s = B[i, 0] * u[0]
        for j in range(1, 4):
            s += B[i, j] * u[j]
        rhs[i] = s + f_ext[i] - Cqd[i] - mu[i] * qd[i] - G[i]
    n = 10
    for j in range(n):
        s = L[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if not s > 0.0:
            return 3
        L[j, j] = np.sqrt(s)
        for i in range(j + 1, n):
            s = L[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / L[j, j]
    for i in range(n):
        s = rhs[i]
        for k in range(i):
            s -= L[i, k] * out[10 + k]
        out[10 + i] = s / L[i, i]
    for i in range(n - 1, -1, -1):
        s = out[10 + i]
        for k in range(i + 1, n):
            s -= L[k, i] * out[10 + k]
        out[10 + i] = s / L[i, i]
    for i in range(10):
        out[i] = qd[i]
    return 0
'''


def generate_sources() -> tuple[str, str]:
    """Python sources of ``_generated_model.py`` (generic) and ``_generated_model_float.py`` (numba)."""
    terms = _terms_code()
    body = _body_lines(terms)
    generic = _HEADER.format(
        doc="model_terms(q, qd, p, sin, cos) -> (M, C(q, qd)·qd, G, B) as flat row-major lists,\n"
        "for any scalar type with +, -, * given its sin and cos."
    )
    generic += "\n\ndef model_terms(q, qd, p, sin, cos):\n" + "\n".join(body) + "\n    return M, Cqd, G, B\n"
    fast = _HEADER.format(
        doc="The same terms as _generated_model.py, compiled with numba for float arrays, and the\n"
        "state derivative of (2.55) with a Cholesky solve."
    )
    fast += "\nimport math\n\nimport numpy as np\nfrom numba import njit\n"
    fast += _TERMS_HEAD + "\n".join(_terms_into_lines(terms)) + "\n"
    fast += _MODEL_TERMS + _DERIVATIVE + _FLOAT_TAIL
    return generic, fast


def main(argv: list[str] | None = None) -> int:
    generic, fast = generate_sources()
    GENERATED_PATH.write_text(generic)
    GENERATED_FLOAT_PATH.write_text(fast)
    print(f"wrote {GENERATED_PATH} and {GENERATED_FLOAT_PATH} ({generic.count(chr(10))} lines each)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
