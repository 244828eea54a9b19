"""The session with a visitor as a UI-free state machine: connect -> placement -> grip -> calibrate -> play -> rest.

The TUI (nao_guide/app/, screens/) and the headless demo (`nao-guide demo`: headless.run_headless, the entry for
`nao-guide` without a terminal too) both drive this.

How a UI drives it
------------------

    guide = Guide(robot, detector, listener=on_event, speaker=speaker, lang="en", table=table, ear=ear)
    # on a WORKER thread (Textual: @work(thread=True, exclusive=True)); blocks until the session is over:
    result = guide.run(song)                   # GuideResult: placed, played, completed, stopped, report, reason
    # or stage by stage, still on the worker thread (e.g. to play several songs after one placement):
    guide.place(); guide.grip(); guide.calibrate(); guide.play(song); guide.play(other); guide.rest()

    # from ANY thread (the UI's key bindings), never blocking:
    guide.press_continue()                     # the "continue" key: same as touching the robot's head
    guide.request_stop()                       # the stop key: arms frozen and lifted clear within 100 ms
                                               # of robot time, in every stage; run() then returns

`listener(event)` is called ON THE WORKER THREAD, synchronously, for every GuideEvent (frozen dataclasses,
guide/events.py); a Textual app forwards them with `app.call_from_thread(...)` or `post_message`. Events:

- StageChanged(stage)                 the session moved on (Stage: connect, placement, grip, ...)
- Said(key, text, advice)             the robot said this (also spoken through `speaker`, queued, never blocking;
                                      with speaker=None through robot.say() on the worker thread)
- Preview(bgr, green_px, blue_px, advice, keypoints_px, heads)
                                      a camera frame to show: green cross where the instrument's centre
                                      should be (the accepted region's nominal pose projected into this frame:
                                      fixed while the head is still), blue cross where the instrument's centre
                                      was seen (None: not seen); the person moves the instrument until the two
                                      meet. The arrow of the next move (advice), beater heads during the servo
                                      check
- Placed(seconds)                     good position, `seconds` (robot time) after "please put it in front of me"
- ServoProgress(message, side, heads) the aim check, step by step
- NoteStruck(bar, index, total, note, side)
- Problem(message)                    something went wrong, in plain words (already said where it matters);
                                      Paused (the song paused) is one
- Finished(result)                    the session is over (also returned by run())
- and the performer's other events, passed on as they are (nao_guide/performer/events.py: Status,
  NoteHeard, Resumed, Spoken, Stopped, Done); a UI shows the ones it wants

Robot time (`robot.time()`, the simulation's clock in the simulation) stamps every event. Nothing here
reads ground truth: the simulated visitor (robot/sim/visitor.py) reaches the guide only through
`sim_hooks` — it hears the events (the structured Advice in Said, never the pose) and acts on the simulated
world when the guide lets time pass (`sim_hooks.update(now)`).

The package: session.py (the Guide and its stages), events.py (what comes out: the events and the result),
pacing.py (GuideConfig, and when to say the next placement instruction), preview.py (what the camera view
shows: the crosses, the beater heads).
"""

from nao_guide.guide.events import (
    EyesChanged,
    Finished,
    GuideEvent,
    GuideResult,
    HeadMark,
    Listener,
    NoteStruck,
    Placed,
    Pointed,
    Preview,
    Problem,
    Said,
    ServoProgress,
    SimHooks,
    Stage,
    StageChanged,
)
from nao_guide.guide.pacing import DEFAULT_GUIDE, GuideConfig
from nao_guide.guide.preview import head_marks
from nao_guide.guide.session import Guide, GuideStopped
from nao_guide.performer.events import Done, NoteHeard, Paused, PlayEvent, Resumed, Spoken, Status, Stopped

__all__ = [
    "DEFAULT_GUIDE",
    "Done",
    "EyesChanged",
    "Finished",
    "Guide",
    "GuideConfig",
    "GuideEvent",
    "GuideResult",
    "GuideStopped",
    "HeadMark",
    "Listener",
    "NoteHeard",
    "NoteStruck",
    "Paused",
    "Placed",
    "PlayEvent",
    "Pointed",
    "Preview",
    "Problem",
    "Resumed",
    "Said",
    "ServoProgress",
    "SimHooks",
    "Spoken",
    "Stage",
    "StageChanged",
    "Status",
    "Stopped",
    "head_marks",
]
