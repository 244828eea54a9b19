"""Speech (speech.py) and the prompt catalogue (prompts.py)."""

from __future__ import annotations

import sys
import threading
import time

import pytest

from nao_guide import prompts
from nao_guide.core.placement import MOVES, TURNS, Advice, AdviceKind
from nao_guide.speech import Speaker, make_speaker, pyttsx3_voice


class RecordingVoice:
    def __init__(self, seconds: float = 0.02) -> None:
        self.seconds = seconds
        self.spoken: list[str] = []
        self.speaking = 0
        self.most_at_once = 0
        self.lock = threading.Lock()

    def __call__(self, text: str) -> None:
        with self.lock:
            self.speaking += 1
            self.most_at_once = max(self.most_at_once, self.speaking)
        time.sleep(self.seconds)
        self.spoken.append(text)
        with self.lock:
            self.speaking -= 1


def test_utterances_are_spoken_in_order_one_at_a_time_without_blocking_the_caller() -> None:
    voice = RecordingVoice(0.02)
    speaker = Speaker(lambda: voice)
    texts = [f"utterance {i}" for i in range(15)]
    t0 = time.perf_counter()
    for text in texts:
        speaker.say(text)
    queued_in = time.perf_counter() - t0
    assert queued_in < 0.1  # 15 utterances of 20 ms each would take 0.3 s if say() blocked
    assert speaker.wait_idle(10.0)
    assert voice.spoken == texts
    assert voice.most_at_once == 1
    assert speaker.available and speaker.notice is None
    speaker.close()


def test_say_from_several_threads_never_overlaps() -> None:
    voice = RecordingVoice(0.005)
    speaker = Speaker(lambda: voice)
    threads = [threading.Thread(target=lambda i=i: [speaker.say(f"{i}-{k}") for k in range(5)]) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert speaker.wait_idle(10.0)
    assert len(voice.spoken) == 20 and voice.most_at_once == 1
    for i in range(4):  # each thread's own order is kept
        mine = [s for s in voice.spoken if s.startswith(f"{i}-")]
        assert mine == [f"{i}-{k}" for k in range(5)]
    speaker.close()


def test_no_engine_says_so_once_and_still_passes_the_words_on() -> None:
    shown: list[str] = []
    speaker = make_speaker("nl", engine="none", on_spoken=shown.append)
    speaker.say("Hallo!")
    speaker.say("Tot ziens!")
    assert speaker.wait_idle(5.0)
    assert not speaker.available
    assert speaker.notice == prompts.render("nl", "no_voice")
    assert shown == ["Hallo!", "Tot ziens!"]
    speaker.close()


def test_a_broken_engine_is_no_engine() -> None:
    def broken() -> None:
        raise RuntimeError("espeak-ng exploded")

    speaker = Speaker(broken)  # type: ignore[arg-type]
    speaker.say("hello")
    assert speaker.wait_idle(5.0)
    assert not speaker.available and speaker.notice
    assert any("exploded" in e for e in speaker.errors)
    speaker.close()


def test_a_voice_that_fails_on_one_utterance_goes_on_with_the_next() -> None:
    spoken: list[str] = []

    def flaky(text: str) -> None:
        if text == "bad":
            raise OSError("audio device busy")
        spoken.append(text)

    speaker = Speaker(lambda: flaky)
    for text in ("one", "bad", "two"):
        speaker.say(text)
    assert speaker.wait_idle(5.0)
    assert spoken == ["one", "two"] and len(speaker.errors) == 1
    speaker.close()


def test_without_pyttsx3_there_is_no_engine(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "pyttsx3", None)  # import fails
    assert pyttsx3_voice("en") is None
    speaker = make_speaker("en", engine="pyttsx3")
    assert not speaker.available and speaker.notice
    speaker.close()


def test_a_real_robot_speaks_with_its_own_voice_the_simulation_with_this_computers() -> None:
    class RealNao:
        sim = None  # a real robot has no simulation controls

        def __init__(self) -> None:
            self.said: list[str] = []

        def say(self, text: str) -> None:
            self.said.append(text)

    nao = RealNao()
    speaker = make_speaker("en", robot=nao)
    speaker.say("Hello!")
    assert speaker.wait_idle(5.0)
    assert nao.said == ["Hello!"]
    speaker.close()
    with pytest.raises(ValueError, match="unknown speech engine"):
        make_speaker("en", engine="loud")


# --- prompts ---------------------------------------------------------------------------------------------
def test_every_prompt_exists_in_both_languages_with_the_same_fields() -> None:
    en, nl = prompts.catalogue("en"), prompts.catalogue("nl")
    assert set(en) == set(nl)
    for key in en:
        assert prompts.fields_of("en", key) == prompts.fields_of("nl", key), key
        assert en[key] != nl[key] or key == "partly_seen", key
    for key in prompts.all_keys():
        for lang in prompts.LANGUAGES:
            text = prompts.render(lang, key, advice=None, title="Twinkle")
            assert text and "{" not in text, (lang, key, text)


def test_every_key_the_guide_says_is_in_the_catalogue() -> None:
    import re
    from pathlib import Path

    package = Path(prompts.__file__).parent / "guide"
    source = "\n".join(p.read_text(encoding="utf-8") for p in sorted(package.glob("*.py")))
    fixed = set(re.findall(r'self\.(?:say|_ask_and_wait)\("([a-z_.]+)"', source))
    assert {"hello", "place_request", "press_head"} <= fixed  # the guide's source was read
    fixed |= {"stopped"}
    assert fixed <= set(prompts.catalogue("en")), fixed - set(prompts.catalogue("en"))
    for side in ("left", "right"):
        for prefix in ("beater_request", "beater_reminder", "regrip", "beater_not_seen"):
            for lang in prompts.LANGUAGES:
                prompts.render(lang, f"{prefix}.{side}")


def test_the_performer_speaks_from_the_catalogue_in_the_guide_s_language() -> None:
    """What the robot says while playing (put the instrument back, a beater lost) is in both languages."""
    import re
    from pathlib import Path

    package = Path(prompts.__file__).parent / "performer"
    source = "\n".join(p.read_text(encoding="utf-8") for p in sorted(package.glob("*.py")))
    said = set(re.findall(r'\b_?say\(f?"([a-z_.{}]+)"', source))
    assert {"put_back", "cannot_play_here", "beater_wrong.{side.value}", "beater_lost.{side.value}"} <= said
    for key in said:
        for side in ("left", "right"):
            for lang in prompts.LANGUAGES:
                assert prompts.render(lang, key.replace("{side.value}", side))
    assert prompts.render("nl", "put_back") != prompts.render("en", "put_back")


@pytest.mark.parametrize("lang", prompts.LANGUAGES)
def test_advice_is_spoken_with_its_amount_in_words_and_the_robots_own_sides(lang: str) -> None:
    for kind in MOVES:
        text = prompts.render(lang, f"advice.{kind.value}", advice=Advice(kind, 2))
        assert ("two centimetres" if lang == "en" else "twee centimeter") in text
    assert prompts.render("en", "advice.left", advice=Advice(AdviceKind.LEFT, 1)) == \
        "Please move it one centimetre to my left."
    assert "your right" in prompts.render("en", "advice.left.wrong_way_explicit", advice=Advice(AdviceKind.LEFT, 3))
    assert "jouw rechterkant" in prompts.render("nl", "advice.left.wrong_way_explicit",
                                                 advice=Advice(AdviceKind.LEFT, 3))
    for kind in TURNS:
        small = prompts.render(lang, f"advice.{kind.value}", advice=Advice(kind, 5))
        big = prompts.render(lang, f"advice.{kind.value}", advice=Advice(kind, 15))
        assert ("a little" if lang == "en" else "een klein beetje") in small
        assert ("fifteen degrees" if lang == "en" else "vijftien graden") in big
    rough = prompts.render(lang, "advice.closer", advice=Advice(AdviceKind.CLOSER, 3, rough=True))
    assert rough.startswith(prompts.catalogue(lang)["partly_seen"].strip())
    far = prompts.render(lang, "advice.closer", advice=Advice(AdviceKind.CLOSER, 3, rough=True, by_colours=True))
    assert far == prompts.render(lang, "advice.closer", advice=Advice(AdviceKind.CLOSER, 3))  # seen whole, far


def test_every_move_of_an_instruction_is_said_in_one_sentence_moves_first() -> None:
    """A first put-down is off on all three axes: one sentence, the turn last, a second centimetre move said
    without its unit again; a follow-up starts "Now" and leaves out "Please move it"."""
    advice = Advice(AdviceKind.LEFT, 7, also=Advice(AdviceKind.CLOCKWISE, 20, also=Advice(AdviceKind.CLOSER, 14)))
    assert prompts.render("en", "advice.left", advice=advice) == (
        "Please move it seven centimetres to my left, fourteen closer to me and turn it twenty degrees clockwise.")
    assert prompts.render("nl", "advice.left", advice=advice) == (
        "Schuif hem zeven centimeter naar mijn linkerkant, veertien naar me toe en draai hem twintig graden met de "
        "klok mee.")
    turn_first = Advice(AdviceKind.ANTICLOCKWISE, 10, also=Advice(AdviceKind.FARTHER, 3))
    assert prompts.render("en", "advice.anticlockwise.next", advice=turn_first) == (
        "Now turn it ten degrees anticlockwise and move it three centimetres away from me.")


def test_unknown_language_or_prompt_is_an_error_naming_what_exists() -> None:
    with pytest.raises(ValueError, match="en, nl"):
        prompts.render("fr", "hello")
    with pytest.raises(ValueError, match="unknown prompt"):
        prompts.render("en", "advice.sideways")


def test_a_sentence_about_a_side_is_said_for_either_side() -> None:
    assert prompts.render("en", "beater_request.left") == ("Please put a beater in my left hand, with the yellow "
                                                           "line at my middle finger, then touch my head.")
    assert prompts.render("en", "beater_request.right") == ("Please put the other beater in my right hand, with "
                                                            "the yellow line at my middle finger, then touch my head.")
    assert prompts.render("nl", "regrip.right").startswith("Mijn rechterstokje zit niet goed. Leg het opnieuw in "
                                                           "mijn rechterhand")
    assert prompts.render("en", "advice.right.wrong_way_explicit", advice=Advice(AdviceKind.RIGHT, 2)) == (
        "That went the other way again. Please slide it two centimetres to my right: that is to your left as you "
        "face me.")
    assert prompts.render("nl", "advice.left", advice=Advice(AdviceKind.LEFT, 1)) == \
        "Schuif hem één centimeter naar mijn linkerkant."


def test_the_servo_s_verdicts_are_said_from_the_catalogue_in_both_languages() -> None:
    from typing import get_args

    from nao_guide.core.nao_model import SIDES, Side
    from nao_guide.core.servo import GripFault, ServoMessage, ServoMessageKind

    assert prompts.servo_words("en", ServoMessage("regrip", Side.LEFT, "too_far_out", 54.6)) == (
        "My left beater is held 55 mm too far out. Please put it back in my left hand so that the yellow line on "
        "the grip lines up with my middle finger.")
    assert prompts.servo_words("en", ServoMessage("not_settled", Side.RIGHT, error_px=7.26, looks=8)) == \
        "my right beater did not settle where I wanted it (7.3 px off after 8 looks)"
    assert prompts.servo_words("nl", ServoMessage("not_seen", Side.RIGHT)).startswith(
        "Ik zie de kop van mijn rechterstokje niet.")
    for kind in get_args(ServoMessageKind):
        for grip in (*get_args(GripFault),) if kind == "regrip" else (None,):
            for side in SIDES:
                message = ServoMessage(kind, side, grip, 12.0, 3.5, 4)
                en, nl = (prompts.servo_words(lang, message) for lang in prompts.LANGUAGES)
                assert en != nl and "{" not in en + nl, (kind, grip)
    with pytest.raises(ValueError, match="en, nl"):
        prompts.servo_words("fr", ServoMessage("not_seen", Side.LEFT))
