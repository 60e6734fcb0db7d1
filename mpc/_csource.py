"""Version-checked patches of the C source CasADi generates for the fused solver.

:mod:`mpc.codegen` applies them to the text written by ``casadi.CodeGenerator`` before it
compiles it.  Each patch looks for the exact text CasADi 3.8 writes; where that text is
not found (another CasADi version), the source is left as generated, the patch is
reported as not applied and the library is built unpatched (same answers, only slower).

``gram`` (always, bit-identical)
    The Gauss-Newton Hessian's product J^T J: CasADi writes ``casadi_trans`` of J and the
    general sparse product ``casadi_mtimes(J^T, J)``.  The patch keeps the transpose (J^T
    in column storage is J by rows) and replaces the product by a kernel that multiplies
    each row of J with itself on the upper triangle only and mirrors it: half the
    products, and every entry is the same products summed in the same (ascending row)
    order as ``casadi_mtimes``, so the same bits (tested).  It falls back to
    ``casadi_mtimes`` unless the result is dense square and its initial value bitwise
    symmetric.
``warm_qp`` (``MPCSettings.qp_warm_start``, DAQP only)
    CasADi's DAQP call starts every QP from an empty working set (``sense`` rebuilt from
    the bounds alone).  ``sqpmethod`` passes its current multipliers as the QP's
    ``lam_x0``/``lam_a0``; the patch marks each constraint with a nonzero multiplier
    active (negative: at its lower bound), which DAQP takes as its initial working set.
    If that set is linearly dependent (DAQP's ``EXIT_OVERDETERMINED_INITIAL``), the QP is
    set up again from the empty set, as unpatched.  The QP and its optimum are the same;
    the active-set path differs, so answers differ by rounding.
"""

from __future__ import annotations

import re

__all__ = ["PATCHES", "apply_patches"]

PATCHES = ("gram", "warm_qp")

# --- gram: J^T J on the upper triangle ---------------------------------------------------

# casadi_trans(J -> J^T), then (comments and copies into the product's start) the product
# casadi_mtimes(J^T, J) into z.
_GRAM_CALL = re.compile(
    r"(  casadi_trans\((\w+),(casadi_s\d+), (\w+), (casadi_s\d+), iw\);\n"
    r"(?:  /\* [^\n]*\*/\n|  casadi_copy\([^\n]*\);\n)*)"
    r"  casadi_mtimes\(\4, \5, \2, \3, (\w+), (casadi_s\d+), w, 0\);"
)
_COPY_INTO = re.compile(r"casadi_copy\([^,]+, [^,]+, (\w+)\);")
_MTIMES = "\nvoid casadi_mtimes("  # the kernel goes right after its definition
_GRAM_KERNEL = r"""/* mpc: z += x*y for y = x' (x = J' by columns, i.e. J by rows), z dense n-by-n.
   Each row of J multiplies itself on the upper triangle, which is then mirrored: the
   products and summation order of casadi_mtimes, half the work.  Falls back to it unless
   z is dense square and bitwise symmetric on entry. */
static void mpc_gram(const casadi_real* x, const casadi_int* sp_x, const casadi_real* y,
    const casadi_int* sp_y, casadi_real* z, const casadi_int* sp_z, casadi_real* w) {
  casadi_int n = sp_x[0], ncol = sp_x[1], k, a, b, i, c;
  const casadi_int *colind = sp_x + 2, *row = sp_x + 3 + ncol;
  int ok = sp_z[0]==n && sp_z[1]==n && sp_z[2+n]==n*n && sp_y[0]==ncol && sp_y[1]==n;
  for (c=0; ok && c<n; ++c) {
    for (i=0; i<c; ++i) {
      if (!(z[i+n*c]==z[c+n*i] && signbit(z[i+n*c])==signbit(z[c+n*i]))) {
        ok = 0;
        break;
      }
    }
  }
  if (!ok) {
    casadi_mtimes(x, sp_x, y, sp_y, z, sp_z, w, 0);
    return;
  }
  for (k=0; k<ncol; ++k) {
    for (a=colind[k]; a<colind[k+1]; ++a) {
      casadi_real xa = x[a];
      casadi_real* zi = z + row[a];
      for (b=a; b<colind[k+1]; ++b) zi[n*row[b]] += xa*x[b];
    }
  }
  for (c=0; c<n; ++c) for (i=0; i<c; ++i) z[c+n*i] = z[i+n*c];
}

"""


def _gram(text: str) -> str | None:
    def call(match: re.Match[str]) -> str:
        jac, sp_jac, jac_t, sp_jac_t, z, sp_z = match.groups()[1:]
        if jac_t in _COPY_INTO.findall(match.group(1)):  # J^T overwritten: leave it
            return match.group(0)
        return f"{match.group(1)}  mpc_gram({jac_t}, {sp_jac_t}, {jac}, {sp_jac}, {z}, {sp_z}, w);"

    if text.count(_MTIMES) != 1:
        return None
    patched = _GRAM_CALL.sub(call, text)
    if patched == text:
        return None
    end = patched.index("\n}\n", patched.index(_MTIMES)) + 3
    return patched[:end] + "\n" + _GRAM_KERNEL + patched[end:]


# --- warm_qp: DAQP's initial working set from the incoming multipliers -------------------

_COLD_SENSE = """  for (i=0;i<p_qp->nx;++i) {
    d->daqp.sense[i] = d_qp->lbx[i]==d_qp->ubx[i] ? 5 : 0;
  }
  for (i=0;i<p_qp->na;++i) {
    d->daqp.sense[p_qp->nx+i] = d_qp->lba[i]==d_qp->uba[i] ? 5 : 0;
  }
"""
# DAQP's sense bits: ACTIVE 1, LOWER 2, IMMUTABLE 4 (an equality: ACTIVE + IMMUTABLE).
_WARM_SENSE = """  /* mpc: the working set of the incoming multipliers (lam < 0: lower bound) */
  for (i=0;i<p_qp->nx;++i) {
    d->daqp.sense[i] = d_qp->lbx[i]==d_qp->ubx[i] ? 5 : !d_qp->lam_x0 ? 0 :
      d_qp->lam_x0[i]<0 ? ACTIVE+LOWER : d_qp->lam_x0[i]>0 ? ACTIVE : 0;
  }
  for (i=0;i<p_qp->na;++i) {
    d->daqp.sense[p_qp->nx+i] = d_qp->lba[i]==d_qp->uba[i] ? 5 : !d_qp->lam_a0 ? 0 :
      d_qp->lam_a0[i]<0 ? ACTIVE+LOWER : d_qp->lam_a0[i]>0 ? ACTIVE : 0;
  }
"""
_SETUP = """  flag = setup_daqp(&d->daqp,&d->work,&(d->res.setup_time));
  if (flag<0) return 1;
"""
# On failure setup_daqp has freed its iterates (and detached the settings) but not the
# LDP data: free that, then set up again from the empty working set, as unpatched.
_SETUP_RETRY = """  flag = setup_daqp(&d->daqp,&d->work,&(d->res.setup_time));
  if (flag==EXIT_OVERDETERMINED_INITIAL) {
    free_daqp_ldp(&d->work);
    for (i=0;i<p_qp->nx;++i) d->daqp.sense[i] = d_qp->lbx[i]==d_qp->ubx[i] ? 5 : 0;
    for (i=0;i<p_qp->na;++i) {
      d->daqp.sense[p_qp->nx+i] = d_qp->lba[i]==d_qp->uba[i] ? 5 : 0;
    }
    d->work.settings = (DAQPSettings*) (&p->settings);
    flag = setup_daqp(&d->daqp,&d->work,&(d->res.setup_time));
  }
  if (flag<0) return 1;
"""


def _warm_qp(text: str) -> str | None:
    if text.count(_COLD_SENSE) != 1 or text.count(_SETUP) != 1:
        return None
    return text.replace(_COLD_SENSE, _WARM_SENSE).replace(_SETUP, _SETUP_RETRY)


_FUNCTIONS = {"gram": _gram, "warm_qp": _warm_qp}


def apply_patches(text: str, names: tuple[str, ...]) -> tuple[str, tuple[str, ...]]:
    """Apply the patches ``names`` (from :data:`PATCHES`) to generated C source.

    Parameters
    ----------
    text : str
        The source written by ``casadi.CodeGenerator``.
    names : tuple of str
        Patches to try, in order.

    Returns
    -------
    str
        The patched source.
    tuple of str
        The patches that were applied (a patch whose expected text was not found is left
        out and changes nothing).
    """
    applied = []
    for name in names:
        patched = _FUNCTIONS[name](text)
        if patched is not None:
            text = patched
            applied.append(name)
    return text, tuple(applied)
