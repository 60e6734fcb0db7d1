"""``claims.csv``, ``claim_verdicts.csv`` and ``claims.md``: the claims table of a study."""

from __future__ import annotations

import csv
import io
from collections.abc import Mapping, Sequence

from experiments.claims import CLAIM_METRICS, ClaimVerdict, TestResult, Verdict

__all__ = [
    "CLAIMS_CSV",
    "CLAIMS_MD",
    "VERDICTS_CSV",
    "claims_csv",
    "claims_markdown",
    "verdicts_csv",
]

CLAIMS_CSV = "claims.csv"
VERDICTS_CSV = "claim_verdicts.csv"
CLAIMS_MD = "claims.md"

#: Human names of the claim metrics.
METRIC_LABELS: Mapping[str, str] = {
    "time_censored": "time to capture, an uncaptured episode counted at the step limit (s)",
    "mean_path_length": "pursuer path length per episode (m)",
}
_SYMBOL = {
    Verdict.HELD: "held",
    Verdict.NOT_HELD: "**not held**",
    Verdict.NOT_SIGNIFICANT: "n.s.",
    Verdict.UNTESTED: "n/a",
}


def _v(value: float | None) -> str:
    return "" if value is None else repr(float(value))


def claims_csv(tests: Sequence[TestResult]) -> str:
    """Return one CSV line per tested hypothesis (empty fields: undefined)."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(
        [
            "variant",
            "metric",
            "family",
            "claim",
            "claim_text",
            "hypothesis",
            "kind",
            "n_pursuers",
            "ratio",
            "ratio2",
            "method_a",
            "method_b",
            "n",
            "effect",
            "ci_low",
            "ci_high",
            "margin",
            "p",
            "p_holm",
            "p_equivalence",
            "p_equivalence_holm",
            "verdict",
        ]
    )
    for t in tests:
        h = t.hypothesis
        writer.writerow(
            [
                t.variant,
                t.metric,
                t.claim.family,
                t.claim.key,
                t.claim.text,
                h.text,
                h.kind,
                h.n_pursuers,
                h.ratios[0],
                h.ratios[1] if len(h.ratios) > 1 else "",
                h.a,
                h.b,
                t.n,
                *(_v(x) for x in (t.effect, t.ci_low, t.ci_high, t.margin, t.p, t.p_holm)),
                _v(t.p_equivalence),
                _v(t.p_equivalence_holm),
                t.verdict.value,
            ]
        )
    return buffer.getvalue()


def verdicts_csv(verdicts: Sequence[ClaimVerdict]) -> str:
    """Return one CSV line per (variant, metric, claim) verdict."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(
        ["variant", "metric", "family", "claim", "claim_text", "verdict", "held", "tested"]
    )
    for v in verdicts:
        writer.writerow(
            [
                v.variant,
                v.metric,
                v.claim.family,
                v.claim.key,
                v.claim.text,
                v.verdict.value,
                v.held,
                v.tested,
            ]
        )
    return buffer.getvalue()


def _p(value: float | None) -> str:
    if value is None:
        return "n/a"
    return f"{value:.1e}" if value < 0.001 else f"{value:.3f}"


def _num(value: float | None, digits: int) -> str:
    return "n/a" if value is None else f"{value:+.{digits}f}"


def _effect(t: TestResult, digits: int) -> str:
    text = _num(t.effect, digits)
    if t.ci_low is not None and t.ci_high is not None:
        text += f" [{t.ci_low:+.{digits}f}, {t.ci_high:+.{digits}f}]"
    if t.margin is not None:
        text += f", margin +-{t.margin:.{digits}f}"
    return text


def verdict_table(
    verdicts: Sequence[ClaimVerdict], metric: str, variants: Sequence[str], family: str
) -> list[str]:
    """Markdown lines: one row per claim of ``family``, one column per variant."""
    rows = [v for v in verdicts if v.metric == metric and v.claim.family == family]
    claims = list(dict.fromkeys(v.claim for v in rows))
    lines = [
        "| claim | " + " | ".join(variants) + " |",
        "|---|" + "---|" * len(variants),
    ]
    for claim in claims:
        cells = []
        for variant in variants:
            found = [v for v in rows if v.claim is claim and v.variant == variant]
            if not found:
                cells.append("")
                continue
            v = found[0]
            tail = f" ({v.held}/{v.tested})" if v.tested and v.verdict is not Verdict.HELD else ""
            cells.append(_SYMBOL[v.verdict] + tail)
        lines.append(f"| {claim.text} | " + " | ".join(cells) + " |")
    return lines


def claims_markdown(
    tests: Sequence[TestResult],
    verdicts: Sequence[ClaimVerdict],
    variants: Mapping[str, str],
    *,
    intro: Sequence[str] = (),
) -> str:
    """Return ``claims.md``: verdict tables per metric, then every test per variant.

    Parameters
    ----------
    tests, verdicts :
        From :func:`experiments.claims.evaluate_claims`.
    variants : mapping
        Variant name -> description, in column order.
    intro : sequence of str
        Paragraphs placed after the title (settings, wall time).
    """
    names = list(variants)
    lines = ["# Robustness of the paper's claims", ""]
    for paragraph in intro:
        lines += [paragraph, ""]
    lines += ["| variant | setting |", "|---|---|"]
    lines += [f"| {name} | {label} |" for name, label in variants.items()]
    lines += [
        "",
        "A claim is *held* if every one of its tests is significant in the claimed direction "
        "(Holm-adjusted p < alpha; for 'alike' the equivalence test), **not held** if any test "
        "is significant the other way (for 'alike': a significant difference), and *n.s.* "
        "(k/m = tests held) otherwise. Definitions: docs/experiments.md.",
        "",
    ]
    metrics = [m for m in CLAIM_METRICS if any(v.metric == m for v in verdicts)]
    for metric in metrics:
        for family, title in (("paper", "The paper's claims"), ("added", "Added questions")):
            if not any(v.claim.family == family and v.metric == metric for v in verdicts):
                continue
            lines += [f"## {title}: {METRIC_LABELS[metric]}", ""]
            lines += verdict_table(verdicts, metric, names, family)
            lines.append("")
    lines += ["## Every test", ""]
    for metric in metrics:
        digits = 1 if metric == "time_censored" else 3
        for variant in names:
            mine = [t for t in tests if t.metric == metric and t.variant == variant]
            if not mine:
                continue
            lines += [
                f"### {variant}: {METRIC_LABELS[metric]}",
                "",
                "| claim | test | n | effect [95 % CI] | p (Holm) | verdict |",
                "|---|---|---|---|---|---|",
            ]
            for t in mine:
                if t.hypothesis.kind == "alike":
                    p = f"equiv. {_p(t.p_equivalence_holm)}, diff. {_p(t.p_holm)}"
                else:
                    p = _p(t.p_holm)
                lines.append(
                    f"| {t.claim.text} | {t.hypothesis.text} | {t.n} | {_effect(t, digits)} | "
                    f"{p} | {_SYMBOL[t.verdict]} |"
                )
            lines.append("")
    return "\n".join(lines)
