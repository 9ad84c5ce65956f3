"""Readable reports of mesh results (``cageopt solve`` and ``check`` of a mesh problem).

They read as the other shapes' reports do: the verdict in upper case on the
first line, then why (the primitive's reason when it has no cage, the failed
steps otherwise), the unit hints, the solves and the three steps of the
argument (:mod:`cageopt.mesh.composite`).
"""

from __future__ import annotations

from cageopt.mesh.composite import Attempt, CompositeCertificate, CompositeResult
from cageopt.problem import Problem
from cageopt.text import describe, verdict_words


def render_composite(problem: Problem, result: CompositeResult) -> str:
    """A readable report of a composite synthesis."""
    fitted = result.fitted
    solves = len(result.attempts)
    lines = [f"{problem.name}: {verdict_words(result.status)}  (mesh through its "
             f"{fitted.primitive.shape} primitive, {solves} solve{'s' * (solves != 1)}, "
             f"{result.time_s:.2f} s)",
             f"  primitive          {describe(fitted.primitive)}  ({fitted.method}, "
             f"contained with slack {fitted.slack:.1e} m)"]
    if not result.caged:
        lines += _reasons(result)
    certificate = result.certificate
    hints = (*result.hints, *(certificate.hints if certificate is not None else ()))
    lines += [f"  hint: {hint}" for hint in dict.fromkeys(hints)]
    lines.append("  solves             primitive clearance: what the solve found")
    lines += [f"    {attempt.clearance_min:.4f} m         {attempt_line(attempt)}"
              for attempt in result.attempts]
    if certificate is not None:
        lines += certificate_lines(certificate)
    return "\n".join(lines)


def _reasons(result: CompositeResult) -> list[str]:
    """Why a composite synthesis found no cage."""
    lines = []
    if result.certificate is not None:
        lines.append("  no cage: the mesh meets the hand at every primitive cage found "
                     f"(fails: {', '.join(result.certificate.failures)})")
    if result.blocking:
        more = "with more primitive clearance, " if result.certificate is not None else ""
        lines.append(f"  {more}blocked by: {result.blocking}")
    return lines


def attempt_line(attempt: Attempt) -> str:
    """What one solve of the primitive found, and so the mesh's verdict there."""
    found = verdict_words(attempt.primitive_status)
    if attempt.failures or attempt.caged:
        found = f"primitive CAGED (margin {attempt.margin:.6f} m)"
        mesh = ("mesh free" if attempt.caged
                else f"mesh fails {', '.join(attempt.failures)}")
        return f"{found}, {mesh} (clearance {attempt.mesh_clearance:.6f} m): " \
               f"{verdict_words(attempt.status)}"
    reason = f" (blocked by: {attempt.blocking})" if attempt.blocking else ""
    return f"primitive {found}{reason}"


def render_composite_certificate(cert: CompositeCertificate, name: str = "") -> str:
    """A readable report of a composite certificate (first line: the verdict)."""
    verdict = verdict_words(cert.status)
    if cert.failures:
        verdict += " (fails: " + ", ".join(cert.failures) + ")"
    return "\n".join([f"{name}: {verdict}" if name else verdict,
                      *(f"  hint: {hint}" for hint in cert.hints), *certificate_lines(cert)])


def certificate_lines(cert: CompositeCertificate) -> list[str]:
    """The configuration and the three steps of the argument."""
    position = ", ".join(f"{v:.4f}" for v in cert.object_pose.position)
    return [f"  theta [rad]        {', '.join(f'{v:.4f}' for v in cert.theta)}",
            f"  object pose        ({position}), q = "
            f"{', '.join(f'{v:.4f}' for v in cert.object_pose.quaternion)}",
            *(f"  {step}" for step in cert.argument)]
