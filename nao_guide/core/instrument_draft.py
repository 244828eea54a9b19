"""An instrument file proposed from a measurement (`nao-guide instrument measure`): what was measured in the
picture, the rest from the shipped instrument, every guess said as a comment for the person who checks it.
The text reads back with `load_instrument` as it is, so the proposal can be tried at once."""

from __future__ import annotations

import textwrap

from nao_guide.core.instrument import Instrument, load_instrument
from nao_guide.core.vision.measure import Measurement

HEADER_WIDTH = 110
"""The header's comment lines are wrapped to this many characters."""
DIATONIC = ("C", "D", "E", "F", "G", "A", "B")
FIRST_OCTAVE = 5
"""The notes are guessed as a C major scale from C5 (the thesis' instrument starts there): a person names them."""


def guessed_notes(count: int) -> list[str]:
    """C5, D5, E5, ... for `count` bars."""
    return [f"{DIATONIC[i % 7]}{FIRST_OCTAVE + i // 7}" for i in range(count)]


def _hex(rgb: tuple[int, int, int]) -> str:
    return "#{:02x}{:02x}{:02x}".format(*rgb)


def draft_text(m: Measurement, measured_from: str, name: str = "", template: Instrument | None = None) -> str:
    """TOML for the measured instrument; `measured_from` says which pictures (for the file's header)."""
    t = template or load_instrument()
    notes = guessed_notes(len(m.bars))
    left, right = (notes[i] for i in m.reference)
    header = (f"Proposed by `nao-guide instrument measure` from {measured_from}. Sizes: from {m.scale_from}. "
              "Measure the pitch (centre to centre of two neighbouring bars) with a ruler; if it differs, run the "
              "measurement again with --pitch-mm. CHECK EVERY VALUE, and NAME THE NOTES: they are guessed as a C "
              "major scale from C5. Colours are as the camera saw them in that light. Then: `nao-guide instrument "
              "check THIS_FILE`.")
    lines = [*textwrap.wrap(header, HEADER_WIDTH, initial_indent="# ", subsequent_indent="# "), "",
        f'name = "{name or f"Measured {len(m.bars)}-bar metallophone"}"',
        f"bar_pitch = {m.pitch:.4f}",
        f"bar_width = {min(m.width, m.pitch * 0.95):.4f}",
        f"bar_thickness = {t.thickness:.4f}      # not measured (a picture from above does not show it): check",
        f"bar_give = {t.give:.4f}",
        f"hover_height = {t.hover_height:.3f}",
        f"partials = {list(t.partials)}       # the sound: a free bar's modes; a recording would measure them",
        f"partial_levels = {list(t.partial_levels)}",
        f"decay_seconds = {list(t.decay_seconds)}",
        "",
        "[frame]",
        f"height = {t.frame.height:.3f}             # not measured: from the table to the bars' top",
        f"margin_x = {t.frame.margin_x:.3f}",
        f"margin_y = {t.frame.margin_y:.3f}",
        f"rail_width = {t.frame.rail_width:.3f}",
        f'colour = "{_hex(m.frame_colour)}"',
        "",
        "# The bars the four corners were marked on.",
        "[keypoints]",
        f'bars = ["{left}", "{right}"]',
    ]
    for note, bar in zip(notes, m.bars, strict=True):
        lines += ["", "[[bar]]", f'note = "{note}"', f"length = {bar.length:.4f}", f'colour = "{_hex(bar.colour)}"']
    return "\n".join(lines) + "\n"


__all__ = ["draft_text", "guessed_notes"]
