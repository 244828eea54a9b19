"""What the robot says, in English and Dutch (the thesis' robot worked at a Dutch museum): a small catalogue.

    render("nl", "advice.closer", advice=Advice(AdviceKind.CLOSER, 2))  # "Schuif hem twee centimeter naar me toe."

Keys are shared by both languages (tests check that every key exists in each, with the same fields).
Sides are the robot's own ("to my left"): the visitor faces the robot, so the explicit variants also say
which side that is for them. Each sentence about a side is written once, with the side as a parameter
(`_SIDE_WORDS`); "regrip.left" is the "regrip" sentence said for the left arm. Amounts come from an Advice
(core/placement.py) and are spoken as words. What the servo reports (core/servo's `ServoMessage`, data) is
said by `servo_words`.
"""

from __future__ import annotations

import itertools
import string
from collections.abc import Mapping

from nao_guide.core.nao_model import SIDES, Side
from nao_guide.core.placement import MOVES, TURNS, Advice, AdviceKind
from nao_guide.core.servo import ServoMessage

LANGUAGES = ("en", "nl")

_EN_NUMBERS = (
    "zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine",
    "ten", "eleven", "twelve", "thirteen", "fourteen", "fifteen", "sixteen", "seventeen", "eighteen", "nineteen",
    "twenty",
)
_NL_NUMBERS = (
    "nul", "één", "twee", "drie", "vier", "vijf", "zes", "zeven", "acht", "negen",
    "tien", "elf", "twaalf", "dertien", "veertien", "vijftien", "zestien", "zeventien", "achttien", "negentien",
    "twintig",
)
_TENS = {"en": {30: "thirty", 40: "forty", 45: "forty-five", 25: "twenty-five", 35: "thirty-five"},
         "nl": {30: "dertig", 40: "veertig", 45: "vijfenveertig", 25: "vijfentwintig", 35: "vijfendertig"}}


def number_words(lang: str, n: int) -> str:
    words = _EN_NUMBERS if lang == "en" else _NL_NUMBERS
    if 0 <= n < len(words):
        return words[n]
    return _TENS[lang].get(n, str(n))


def amount_words(lang: str, advice: Advice, unit: bool = True) -> str:
    """"two centimetres", "one centimetre", "a little", "fifteen degrees" (or the Dutch); without the unit
    ("ten"), for a move said after one in the same unit ("two centimetres to my left and ten closer to me")."""
    n = round(advice.amount)
    if advice.unit == "cm" and not unit:
        return number_words(lang, n)
    if advice.unit == "cm":
        if lang == "en":
            return f"{number_words(lang, n)} centimetre{'s' if n != 1 else ''}"
        return f"{number_words(lang, n)} centimeter"
    if advice.unit == "deg":
        if n <= 5:
            return "a little" if lang == "en" else "een klein beetje"
        return f"{number_words(lang, n)} degrees" if lang == "en" else f"{number_words(lang, n)} graden"
    return ""


_SIDE_WORDS: dict[str, dict[Side, dict[str, str]]] = {
    "en": {Side.LEFT: {"side": "left", "other": "right", "which": "a beater"},
           Side.RIGHT: {"side": "right", "other": "left", "which": "the other beater"}},
    "nl": {Side.LEFT: {"side": "linker", "other": "rechter", "which": "een stokje"},
           Side.RIGHT: {"side": "rechter", "other": "linker", "which": "het andere stokje"}},
}
"""How a side is said: the robot's own ({side}), the visitor's ({other}: they face the robot), and which
beater a hand is asked for ({which}: the left hand's comes first). Dutch joins the side to its noun
("{side}hand": linkerhand)."""

SIDE_KINDS = (AdviceKind.LEFT, AdviceKind.RIGHT)
"""Advice kinds that are a side: said by their table's one "side" sentence."""
DIRECTION_KINDS = tuple(k.value for k in (*MOVES, *TURNS))
"""Advice kinds said with an amount ("advice.<kind>")."""

_DIRECTIONS: dict[str, dict[str, str]] = {
    "en": {
        "closer": "Please move it {amount} closer to me.",
        "farther": "Please move it {amount} away from me.",
        "side": "Please move it {amount} to my {side}.",
        "clockwise": "Please turn it {amount} clockwise.",
        "anticlockwise": "Please turn it {amount} anticlockwise.",
    },
    "nl": {
        "closer": "Schuif hem {amount} naar me toe.",
        "farther": "Schuif hem {amount} van me af.",
        "side": "Schuif hem {amount} naar mijn {side}kant.",
        "clockwise": "Draai hem {amount} met de klok mee.",
        "anticlockwise": "Draai hem {amount} tegen de klok in.",
    },
}
_EXPLICIT: dict[str, dict[str, str]] = {
    "en": {
        "closer": "Please slide it {amount} toward my body.",
        "farther": "Please slide it {amount} toward yourself, away from my body.",
        "side": "Please slide it {amount} to my {side}: that is to your {other} as you face me.",
        "clockwise": "Please turn it {amount} clockwise, like the hands of a clock seen from above.",
        "anticlockwise": "Please turn it {amount} anticlockwise, against the hands of a clock seen from above.",
    },
    "nl": {
        "closer": "Schuif hem {amount} naar mijn lichaam toe.",
        "farther": "Schuif hem {amount} naar jezelf toe, van mijn lichaam af.",
        "side": "Schuif hem {amount} naar mijn {side}kant: dat is jouw {other}kant als je naar me kijkt.",
        "clockwise": "Draai hem {amount} met de wijzers van de klok mee, van bovenaf gezien.",
        "anticlockwise": "Draai hem {amount} tegen de wijzers van de klok in, van bovenaf gezien.",
    },
}
_SHORT: dict[str, dict[str, str]] = {
    "en": {
        "closer": "{amount} closer to me.",
        "farther": "{amount} away from me.",
        "side": "{amount} to my {side}.",
        "clockwise": "turn it {amount} clockwise.",
        "anticlockwise": "turn it {amount} anticlockwise.",
    },
    "nl": {
        "closer": "{amount} naar me toe.",
        "farther": "{amount} van me af.",
        "side": "{amount} naar mijn {side}kant.",
        "clockwise": "draai hem {amount} met de klok mee.",
        "anticlockwise": "draai hem {amount} tegen de klok in.",
    },
}
"""Follow-ups to an instruction just given (the person knows what is meant): shorter."""
SHORT_VARIANTS = ("next", "more", "too_far", "wrong_way")

_PREFIX: dict[str, dict[str, str]] = {
    "en": {"": "", "next": "Now ", "again": "Once more. ", "more": "A bit more: ", "too_far": "Too far: ",
           "wrong_way": "Oops, the other way: ", "wrong_way_explicit": "That went the other way again. "},
    "nl": {"": "", "next": "Nu ", "again": "Nog een keer. ", "more": "Nog een stukje: ", "too_far": "Te ver: ",
           "wrong_way": "Oeps, de andere kant op: ", "wrong_way_explicit": "Dat ging weer de andere kant op. "},
}

_FIXED: dict[str, dict[str, str]] = {
    "en": {
        "hello": "Hello! I am NAO, and I would like to play the metallophone for you.",
        "place_request": "Please put the metallophone in front of me, long bars on my left.",
        "advice.not_seen": "I can't see the metallophone. Please put it right in front of me, about twenty "
                           "centimetres from my body.",
        "advice.not_seen.again": "I still can't see the metallophone. Please put it on the table right in front "
                                 "of me, about twenty centimetres from my body.",
        "advice.good": "The metallophone is in a good position. Stop moving it, please.",
        "good": "The metallophone is in a good position. Stop moving it, please.",
        "partly_seen": "I can only see part of it. ",
        "start_over": "Let's start again. Please put the metallophone right in front of me, about twenty "
                      "centimetres from my body, with the long bars on my left.",
        "give_up": "I'm sorry, I can't get the metallophone into a good place. Please ask a member of staff "
                   "for help.",
        "give_up_touch": "Nobody touched my head, so I stop here. Please ask a member of staff to start me "
                         "again.",
        "table_high": "The table is too high for me to play the metallophone on it. Please ask a member of staff "
                      "for a lower table.",
        "table_low": "The table is too low for me to play the metallophone on it. Please ask a member of staff "
                     "for a higher table.",
        "press_head": "Now please touch the top of my head to go on.",
        "press_head_again": "Please touch the top of my head when you are ready.",
        "beater_thanks": "Thank you, I've got it.",
        "give_up_beater": "I'm sorry, I can't hold the beaters right. Please ask a member of staff for help.",
        "calibrate": "Let me check my aim. Please don't touch the metallophone.",
        "moved_since": "The metallophone has moved. Let's put it right again.",
        "aim_ok": "My aim is good.",
        "aim_rough": "I checked my aim as well as I could see. I will listen to every note, and check again if "
                     "one goes wrong.",
        "learn_to_hear": "First I play every bar once, to learn how each of them sounds in this room.",
        "put_back": "Please put the metallophone back in front of me.",
        "cannot_play_here": "I cannot see the metallophone where I can play it, so I stop here.",
        "play_start": "Now I will play {title}.",
        "play_done": "That was {title}. Thank you for listening!",
        "play_failed": "I'm sorry, that did not go as it should.",
        "stopped": "Stopping.",
        "bye": "I am going to rest now. Goodbye!",
        "no_voice": "No speech engine was found: the robot's words are shown on screen only.",
    },
    "nl": {
        "hello": "Hallo! Ik ben NAO, en ik wil graag de metallofoon voor je spelen.",
        "place_request": "Zet de metallofoon voor me neer, lange staven aan mijn linkerkant.",
        "advice.not_seen": "Ik zie de metallofoon niet. Zet hem recht voor me neer, ongeveer twintig centimeter "
                           "van mijn lichaam.",
        "advice.not_seen.again": "Ik zie de metallofoon nog steeds niet. Zet hem op de tafel recht voor me, "
                                 "ongeveer twintig centimeter van mijn lichaam.",
        "advice.good": "De metallofoon staat goed. Je kunt hem nu loslaten.",
        "good": "De metallofoon staat goed. Je kunt hem nu loslaten.",
        "partly_seen": "Ik zie maar een deel ervan. ",
        "start_over": "Laten we opnieuw beginnen. Zet de metallofoon recht voor me neer, ongeveer twintig "
                      "centimeter van mijn lichaam, met de lange staven aan mijn linkerkant.",
        "give_up": "Het spijt me, het lukt me niet om de metallofoon goed neer te zetten. Vraag een medewerker "
                   "om hulp.",
        "give_up_touch": "Niemand heeft mijn hoofd aangeraakt, dus ik stop hier. Vraag een medewerker om mij "
                         "opnieuw te starten.",
        "table_high": "De tafel is te hoog om er de metallofoon op te bespelen. Vraag een medewerker om een "
                      "lagere tafel.",
        "table_low": "De tafel is te laag om er de metallofoon op te bespelen. Vraag een medewerker om een "
                     "hogere tafel.",
        "press_head": "Raak nu de bovenkant van mijn hoofd aan om verder te gaan.",
        "press_head_again": "Raak de bovenkant van mijn hoofd aan als je klaar bent.",
        "beater_thanks": "Dank je, ik heb hem.",
        "give_up_beater": "Het spijt me, ik kan de stokjes niet goed vasthouden. Vraag een medewerker om hulp.",
        "calibrate": "Ik controleer even waar ik sla. Raak de metallofoon niet aan.",
        "moved_since": "De metallofoon is verschoven. Laten we hem opnieuw goed zetten.",
        "aim_ok": "Ik sla goed.",
        "aim_rough": "Ik heb mijn slag gecontroleerd, zo goed als ik kon zien. Ik luister naar elke noot, en "
                     "controleer opnieuw als er een misgaat.",
        "learn_to_hear": "Eerst speel ik elke staaf één keer, om te leren hoe ze in deze ruimte klinken.",
        "put_back": "Zet de metallofoon alsjeblieft terug voor me.",
        "cannot_play_here": "Ik zie de metallofoon niet op een plek waar ik hem kan bespelen, dus ik stop "
                            "hier.",
        "play_start": "Nu speel ik {title}.",
        "play_done": "Dat was {title}. Bedankt voor het luisteren!",
        "play_failed": "Het spijt me, dat ging niet zoals het hoort.",
        "stopped": "Ik stop.",
        "bye": "Ik ga nu rusten. Tot ziens!",
        "no_voice": "Er is geen spraakprogramma gevonden: wat de robot zegt staat alleen op het scherm.",
    },
}

_BY_SIDE: dict[str, dict[str, str]] = {
    "en": {
        "beater_request": "Please put {which} in my {side} hand, with the yellow line at my middle finger, then "
                          "touch my head.",
        "beater_reminder": "I am waiting for a beater in my {side} hand. Touch my head when it is in.",
        "regrip": "My {side} beater is not held right. Please put it back in my {side} hand so that the yellow "
                  "line lines up with my middle finger, then touch my head.",
        "beater_not_seen": "I can't see my {side} beater. Please put it in my {side} hand with the yellow line at "
                           "my middle finger, then touch my head.",
        "beater_wrong": "My {side} beater is not held right.",
        "beater_lost": "I can't see my {side} beater any more.",
    },
    "nl": {
        "beater_request": "Leg {which} in mijn {side}hand, met de gele streep bij mijn middelvinger, en raak dan "
                          "mijn hoofd aan.",
        "beater_reminder": "Ik wacht op een stokje in mijn {side}hand. Raak mijn hoofd aan als het erin zit.",
        "regrip": "Mijn {side}stokje zit niet goed. Leg het opnieuw in mijn {side}hand, met de gele streep bij "
                  "mijn middelvinger, en raak dan mijn hoofd aan.",
        "beater_not_seen": "Ik zie mijn {side}stokje niet. Leg het in mijn {side}hand met de gele streep bij mijn "
                           "middelvinger, en raak dan mijn hoofd aan.",
        "beater_wrong": "Mijn {side}stokje zit niet goed.",
        "beater_lost": "Ik zie mijn {side}stokje niet meer.",
    },
}
"""Prompts about one arm, keyed "<prompt>.<side>" ("regrip.left")."""

_SERVO: dict[str, dict[str, str]] = {
    "en": {
        "regrip": "My {side} beater is {why}. Please put it back in my {side} hand so that the yellow line on "
                  "the grip lines up with my middle finger.",
        "not_seen": "I cannot see the head of my {side} beater. Please put the beater in my {side} hand so that "
                    "the yellow line on the grip lines up with my middle finger.",
        "not_over_bar": "I could not see my {side} beater over the red bar, so I check my aim on the other bars",
        "not_settled": "my {side} beater did not settle where I wanted it ({error_px:.1f} px off after {looks} "
                       "looks)",
    },
    "nl": {
        "regrip": "Mijn {side}stokje zit {why}. Leg het opnieuw in mijn {side}hand, zodat de gele streep op "
                  "het handvat bij mijn middelvinger zit.",
        "not_seen": "Ik zie de kop van mijn {side}stokje niet. Leg het stokje in mijn {side}hand, zodat de gele "
                    "streep op het handvat bij mijn middelvinger zit.",
        "not_over_bar": "Ik zag mijn {side}stokje niet boven de rode staaf, dus ik controleer mijn slag op de "
                        "andere staven",
        "not_settled": "mijn {side}stokje kwam niet waar ik het wilde ({error_px:.1f} px ernaast na {looks} keer "
                       "kijken)",
    },
}
"""What the servo reports of an arm (`ServoMessage.kind`); {why} for "regrip" is one of `_GRIP`."""
_GRIP: dict[str, dict[str, str]] = {
    "en": {"unreachable": "held so far off that I cannot reach the bars with it",
           "too_far_out": "held {mm:.0f} mm too far out", "too_far_in": "held {mm:.0f} mm too far in",
           "off": "{mm:.0f} mm from where it belongs"},
    "nl": {"unreachable": "zo ver uit zijn plek dat ik de staven er niet mee kan bereiken",
           "too_far_out": "{mm:.0f} mm te ver naar buiten", "too_far_in": "{mm:.0f} mm te ver naar binnen",
           "off": "{mm:.0f} mm naast zijn plek"},
}
"""How a beater is held wrong (`ServoMessage.grip`)."""


def _with_sides(lang: str) -> dict[str, str]:
    """The fixed prompts of `lang`, with each side's variant of every sentence about a side."""
    out = dict(_FIXED[lang])
    for key, text in _BY_SIDE[lang].items():
        for side in SIDES:
            out[f"{key}.{side.value}"] = text.format(**_SIDE_WORDS[lang][side])
    return out


_PROMPTS = {lang: _with_sides(lang) for lang in LANGUAGES}

VARIANTS = tuple(_PREFIX["en"])
"""Advice keys are "advice.<kind>" or "advice.<kind>.<variant>" with one of these variants."""


def _advice_text(lang: str, kind: str, variant: str, advice: Advice) -> str:
    table = _EXPLICIT if variant == "wrong_way_explicit" else _SHORT if variant in SHORT_VARIANTS else _DIRECTIONS
    body = _move_words(table, lang, kind, advice)
    others = advice.parts()[1:]  # said with it, the short way: the moves, then the turn
    parts = [advice, *(p for p in others if p.kind in MOVES), *(p for p in others if p.kind in TURNS)]
    for i, (before, part) in enumerate(itertools.pairwise(parts), start=2):
        verb = _MOVE_VERB[lang] if before.kind in TURNS and part.kind in MOVES else ""
        joint = _AND[lang] if i == len(parts) else ", "
        same_unit = before.kind in MOVES and part.kind in MOVES
        body = body.rstrip(".") + joint + verb + _move_words(_SHORT, lang, part.kind.value, part, not same_unit)
    prefix = _PREFIX[lang][variant]
    if advice.rough and not advice.by_colours and variant in ("", "again"):
        prefix = _FIXED[lang]["partly_seen"] + prefix
    return prefix + body


def _move_words(table: dict[str, dict[str, str]], lang: str, kind: str, advice: Advice, unit: bool = True) -> str:
    side = kind in SIDE_KINDS
    words = _SIDE_WORDS[lang][Side(kind)] if side else {}
    return table[lang]["side" if side else kind].format(amount=amount_words(lang, advice, unit), **words)


_AND = {"en": " and ", "nl": " en "}
"""Joins an instruction's last move to the others (a comma before the ones between) ..."""
_MOVE_VERB = {"en": "move it ", "nl": "schuif hem "}
"""... and says a move's verb when the one before it was a turn ("turn it ... and move it ...")."""


def all_keys() -> list[str]:
    """Every key the catalogue renders (advice keys included)."""
    out = list(_PROMPTS["en"])
    for kind in DIRECTION_KINDS:
        out += [f"advice.{kind}"] + [f"advice.{kind}.{v}" for v in VARIANTS if v]
    return out


def _check_language(lang: str) -> None:
    if lang not in LANGUAGES:
        raise ValueError(f"unknown language {lang!r}: use one of {', '.join(LANGUAGES)}")


def render(lang: str, key: str, advice: Advice | None = None, **fields: object) -> str:
    """The words for `key` in `lang` ("en" or "nl"). Advice keys need `advice`; others take their fields
    ({title} for play_start/play_done). Unknown language or key: ValueError naming what exists."""
    _check_language(lang)
    if key in _PROMPTS[lang]:
        return _PROMPTS[lang][key].format(**fields) if fields else _PROMPTS[lang][key].replace("{title}", "")
    parts = key.split(".")
    if parts[0] == "advice" and len(parts) in (2, 3) and parts[1] in DIRECTION_KINDS:
        variant = parts[2] if len(parts) == 3 else ""
        if variant in _PREFIX[lang]:
            if advice is None:
                advice = Advice(AdviceKind(parts[1]), 1.0)
            return _advice_text(lang, parts[1], variant, advice)
    if parts[0] == "advice" and len(parts) == 3 and parts[1] in ("not_seen", "good"):
        return _FIXED[lang].get(f"advice.{parts[1]}.again", _FIXED[lang][f"advice.{parts[1]}"])
    raise ValueError(f"unknown prompt {key!r}")


def fields_of(lang: str, key: str) -> set[str]:
    """The {fields} a fixed prompt takes (for the catalogue's tests)."""
    text = _PROMPTS[lang].get(key, "")
    return {name for _, name, _, _ in string.Formatter().parse(text) if name}


def catalogue(lang: str) -> Mapping[str, str]:
    """The fixed prompts of one language (advice texts are built from their parts)."""
    return _PROMPTS[lang]


def servo_words(lang: str, message: ServoMessage) -> str:
    """What the robot says of an arm's servo verdict (core/servo reports it as data) in `lang`."""
    _check_language(lang)
    why = _GRIP[lang][message.grip].format(mm=message.mm) if message.grip is not None else ""
    return _SERVO[lang][message.kind].format(why=why, error_px=message.error_px, looks=message.looks,
                                            **_SIDE_WORDS[lang][message.side])

