"""One printed line per registered capture, as the capture-registration studies show it."""

from __future__ import annotations

__all__ = ["capture_line"]


def capture_line(row: dict, prefix: str = "") -> str:
    """``row`` of helpers.capture_families.register_family_case (plus its optional
    ``face_to_true_surface_mm``) as one line after ``prefix``: errors, scan-to-fit median,
    registration, seconds, and what the rest stage kept (its gain, the blend's seen share)."""
    rest = row["rest"] or {}
    gain = (1.0 - rest["loss_rested_mm"] / rest["loss_family_mm"]) if "loss_rested_mm" in rest else None
    surface = (f", face to the true surface {row['face_to_true_surface_mm']:.3f} mm"
               if "face_to_true_surface_mm" in row else "")
    blend = f", blend seen {rest['blend_seen']:.2f}" if "blend_seen" in rest else ""
    return (f"{prefix}{row['amplitude']:6.0f}: mean {row['mean_error_mm']:.3f} mm, moving "
            f"{row['moving_mean_error_mm']:.3f} mm (true max {row['true_motion_max_mm']:.1f}), scan-to-fit "
            f"median {row['scan_to_fit_median_mm']:.3f} mm ({row['scan_covered_share']:.0%} of the scan covered; "
            f"the face's {row['scan_to_face_median_mm']:.3f}){surface}, {row['registration']}, {row['seconds']:.1f} s, "
            f"rest {rest.get('kept')}{' by the texture' if rest.get('by_texture') else ''} (gain {'-' if gain is None else f'{gain:.0%}'}{blend}){_flow(row)}{_marks(row)}")


def _flow(row: dict) -> str:
    """What the texture-flow step did, when it ran."""
    f = row.get("texture_flow")
    if not f:
        return ""
    return (f", texture flow {f['rounds_kept']} rounds (grey difference {f['loss_before']:.4f} -> {f['loss_after']:.4f}, "
            f"slide mean {f['slide_mean_mm']:.2f} / max {f['slide_max_mm']:.1f} mm, trusted {f['trusted_share']:.2f})")


def _marks(row: dict) -> str:
    """What the skin-marks step did, when it ran."""
    m = row.get("skin_marks")
    if not m:
        return ""
    offsets = " ".join(f"{a:.2f}->{b:.2f}" for a, b in m["median_offset_mm"])
    return (f", marks {m['neutral_marks']} / {m['capture_marks']}, matched {m['matched']}, "
            f"{m['rounds_kept']} rounds kept (median offset mm {offsets or '-'})")
