"""A picture of a talk for checking lip sync: waveform, phonemes, viseme weights, FAP fields.

Four rows on one time axis: the audio with each phoneme's span and IPA symbol; the
coarticulated weight of every viseme (one colour each, a dot where each phoneme's centre
is, on its own viseme's curve, so a peak off its dot is a sync error); the FAP 1 fields sent
(select1 and its blend share); and the expressions, blinks and head pitch of the stream.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from headmodel.atomic import atomic_path
from headmodel.faps import EXPRESSIONS, VISEMES, fap_number

__all__ = ["timeline_figure", "timeline_png", "write_timeline"]

_LIDS = fap_number("close_t_l_eyelid") - 1
_PITCH = fap_number("head_pitch") - 1


def timeline_figure(talk, *, width_in: float | None = None):
    """A matplotlib Figure of ``talk`` (a :class:`pipeline.speech.talk.Talk`).

    A bare Figure on the Agg canvas, not pyplot: no global figure manager, so ``say`` can draw
    it on a thread while its frames render.
    """
    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    sp, st = talk.speech, talk.stream
    t = np.arange(st.n_frames) / st.fps
    width = width_in or float(np.clip(3.0 + 4.0 * sp.duration_s, 8.0, 40.0))
    fig = Figure(figsize=(width, 8.5))
    FigureCanvasAgg(fig)
    ax = fig.subplots(4, 1, sharex=True, gridspec_kw={"height_ratios": [1.2, 1.6, 0.8, 0.9]})
    colours = matplotlib.colormaps["tab20"](np.linspace(0, 1, 20))[:len(VISEMES)]
    # audio and phonemes
    ta = np.arange(len(sp.samples)) / sp.sample_rate
    step = max(1, len(ta) // 20000)
    ax[0].plot(ta[::step], sp.samples[::step] / 32768.0, lw=0.4, color="0.3")
    for p, v in zip(sp.phonemes, talk.visemes):
        ax[0].axvline(p.start_s, color="0.8", lw=0.5)
        ax[0].text(p.centre_s, 0.85, p.symbol or "_", ha="center", va="top", fontsize=7, color=colours[v])
    ax[0].set_ylim(-1, 1)
    ax[0].set_ylabel("audio")
    ax[0].set_title(talk.text.strip()[:160], fontsize=9, loc="left")
    # viseme weights, phoneme centres
    for v in range(1, len(VISEMES)):
        if talk.weights[:, v].max() > 0.05:
            ax[1].plot(t, talk.weights[:, v], color=colours[v], lw=1.0, label=VISEMES[v])
    for p, v in zip(sp.phonemes, talk.visemes):
        if v:
            k = min(int(round(p.centre_s * st.fps)), st.n_frames - 1)
            ax[1].plot([p.centre_s], [talk.weights[k, v]], "o", ms=3, color=colours[v])
    ax[1].set_ylim(0, 1.05)
    ax[1].set_ylabel("viseme weight")
    ax[1].legend(ncol=8, fontsize=7, loc="upper right")
    # FAP 1 as sent
    sel = st.viseme[:, 0]
    ax[2].scatter(t, st.viseme[:, 2] / 63.0, c=colours[sel], s=6)
    ax[2].set_ylim(0, 1.05)
    ax[2].set_ylabel("FAP 1\nblend/63")
    # expressions, blinks, nods
    for col in (0, 2):
        for e in np.unique(st.expression[:, col]):
            if e:
                y = np.where(st.expression[:, col] == e, st.expression[:, col + 1] / 63.0, np.nan)
                ax[3].plot(t, y, lw=1.2, label=EXPRESSIONS[e] if col == 0 else None)
    lids = np.nan_to_num(st.values[:, _LIDS]) / 1024.0
    ax[3].plot(t, lids, lw=0.8, color="k", ls=":", label="blink")
    pitch = np.nan_to_num(st.values[:, _PITCH]) * 1e-5
    if np.abs(pitch).max() > 0:
        ax[3].plot(t, pitch / max(np.abs(pitch).max(), 1e-9), lw=0.8, color="tab:brown", ls="--",
                   label="nod (scaled)")
    ax[3].set_ylim(-0.05, 1.1)
    ax[3].set_ylabel("expression,\nblink, nod")
    ax[3].set_xlabel("time (s)")
    ax[3].legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    return fig


def timeline_png(talk) -> bytes:
    """The timeline picture, PNG-encoded in memory."""
    buf = io.BytesIO()
    timeline_figure(talk).savefig(buf, format="png", dpi=90)
    return buf.getvalue()


def write_timeline(talk, path: str | Path, *, png: bytes | None = None) -> None:
    """The timeline picture (or ``png``, drawn before by :func:`timeline_png`) written atomically."""
    data = png if png is not None else timeline_png(talk)
    with atomic_path(path, suffix=".png") as tmp:
        tmp.write_bytes(data)
