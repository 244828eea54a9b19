"""Whether NAO's arms span an instrument: which bars no arm reaches where the instrument should stand.

Asked of a new instrument before anything else (`nao-guide instrument check`, and every session as it
starts): an instrument too wide for the arms cannot be played wherever a visitor puts it, and the robot says
which bars it cannot reach rather than asking for it to be moved again and again. Solved from the IK's own
seeds, or from a reach table's postures where one has been made (faster).
"""

from __future__ import annotations

from dataclasses import dataclass

from nao_guide.core.instrument import Instrument
from nao_guide.core.kinematics.reach import ReachTable
from nao_guide.core.kinematics.targets import bar_targets, unplayable
from nao_guide.core.placement import ACCEPTED, AcceptedRegion


@dataclass(frozen=True)
class Span:
    """Which bars of an instrument the arms reach in the accepted region."""

    instrument: str
    beyond_reach: tuple[str, ...]
    """Bars no arm reaches even with the instrument in the middle of the region: it is too wide (or too long)."""
    beyond_reach_at_edges: tuple[str, ...]
    """Bars some corner of the region puts out of every arm's reach (the region is too wide for it there)."""

    @property
    def playable(self) -> bool:
        return not self.beyond_reach

    def message(self) -> str:
        """One sentence for people: what the arms cannot reach, or that they reach every bar."""
        if self.beyond_reach:
            return (f"my arms cannot reach {_names(self.beyond_reach)} of the {self.instrument}, wherever it "
                    "stands: it is too wide for me (an instrument with fewer or narrower bars fits)")
        if self.beyond_reach_at_edges:
            return (f"I reach every bar of the {self.instrument} in the middle of where it should stand, but not "
                    f"{_names(self.beyond_reach_at_edges)} at the edges of that place: put it right in front of me")
        return f"I reach every bar of the {self.instrument} wherever it stands in front of me"


def _names(notes: tuple[str, ...]) -> str:
    return notes[0] if len(notes) == 1 else ", ".join(notes[:-1]) + f" and {notes[-1]}"


def arm_span(instrument: Instrument, region: AcceptedRegion = ACCEPTED, table: ReachTable | None = None,
             edges_too: bool = True) -> Span:
    """The bars out of reach at the region's nominal pose and (`edges_too`, nine times as long) at any of
    its eight extreme placements."""
    nominal = {t.note for t in unplayable(bar_targets(region.nominal_pose(), instrument, table=table))}
    edges: set[str] = set()
    if not nominal and edges_too:
        for T in region.corners():
            edges |= {t.note for t in unplayable(bar_targets(T, instrument, table=table))}
    order = instrument.notes
    return Span(instrument.name, tuple(n for n in order if n in nominal), tuple(n for n in order if n in edges))


__all__ = ["Span", "arm_span"]
