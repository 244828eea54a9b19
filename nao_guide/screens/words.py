"""The screens' own words for museum staff, in English and Dutch (`--lang`); what the robot says comes from
nao_guide/prompts.py. The help has its own text per language (screens/help.py); the song editor is in English
for now."""

from __future__ import annotations

WORDS: dict[str, dict[str, str]] = {
    "en": {
        "welcome": ("[b]Hello! I am NAO, and I play the metallophone.[/b]\n\n"
                    "I will ask you to put the metallophone in front of me and tell you how to move it, ask for my "
                    "two beaters, check my aim with my camera, and then play a song. Children can write their own "
                    "songs in the song editor (F2)."),
        "sim": "The simulation (no robot needed)",
        "nao": "A real NAO at:",
        "instrument": "Instrument:",
        "start": "Start",
        "editor": "Song editor",
        "help": "Help",
        "connecting": "connecting to {where} ...",
        "the_sim": "the simulation",
        "no_address": "Type the robot's address first, e.g. tcp://nao.local:9559",
        "failed": "[b]Could not connect:[/b] {reason}",
        "first_words": "Please put the metallophone in front of me.",
        "where": "[b]Where it is[/b]",
        "waiting": "waiting for the first look ...",
        "looking": "looking ...",
        "not_seen": "I cannot see the metallophone.",
        "rough": "I see part of it (rough).",
        "seen": "I see it.",
        "good": "Good position, after {seconds} s.",
        "crosses": "[green]+[/] where I want it\n[blue]+[/] where I see it",
        "keys_visitor": "A simulated visitor moves the metallophone as I ask: watch. Esc stops.",
        "keys_sim": "[b]Keys[/b] ←→↑↓ move the metallophone  [ ] turn it  Enter: the head button",
        "keys_nao": "[b]Keys[/b] Enter: the head button (or touch it)",
        "said": "[b]What I said[/b]",
        "beaters_please": "The beaters, please.",
        "beaters": "[b]Beaters[/b]",
        "aim": "[b]Aim check[/b]",
        "heads": "[yellow]o[/] head seen  [red]o[/] where I expect it",
        "left": "left",
        "right": "right",
        "asked": "[b]asked for[/b]",
        "held_wrong": "[b]held wrong: asked again[/b]",
        "in_hand": "in my hand ✔",
        "aim_ok": "My aim is right.",
        "aim_rough": "Aim checked as well as I could see: I listen to every note.",
        "which_song": "Which song shall I play?",
        "not_for": "{n} more songs need bars the {instrument} does not have (`nao-guide songs list` says which).",
        "col_song": "Song",
        "col_by": "By",
        "col_length": "Length",
        "ready": "Ready: choose a song and press Enter.",
        "next": "next: [b]{title}[/b]",
        "note": "note {n} of {total}: {name}",
        "still_playing": "I am still playing: press Esc to stop first.",
        "another": "{text}  Choose another song?",
        "stopped": "Stopped",
        "over": "The session is over",
        "again": "{why}. Ctrl+R starts again.",
    },
    "nl": {
        "welcome": ("[b]Hallo! Ik ben NAO, en ik speel metallofoon.[/b]\n\n"
                    "Ik vraag je de metallofoon voor me neer te zetten en zeg hoe je hem moet schuiven, ik vraag om "
                    "mijn twee stokjes, ik controleer met mijn camera of ik goed mik, en dan speel ik een liedje. "
                    "Kinderen kunnen zelf liedjes schrijven in de liedjesmaker (F2)."),
        "sim": "De simulatie (geen robot nodig)",
        "nao": "Een echte NAO op:",
        "instrument": "Instrument:",
        "start": "Start",
        "editor": "Liedjesmaker",
        "help": "Hulp",
        "connecting": "verbinden met {where} ...",
        "the_sim": "de simulatie",
        "no_address": "Typ eerst het adres van de robot, bijvoorbeeld tcp://nao.local:9559",
        "failed": "[b]Geen verbinding:[/b] {reason}",
        "first_words": "Zet de metallofoon voor me neer, alsjeblieft.",
        "where": "[b]Waar hij staat[/b]",
        "waiting": "ik wacht op de eerste blik ...",
        "looking": "ik kijk ...",
        "not_seen": "Ik zie de metallofoon niet.",
        "rough": "Ik zie een deel ervan (ruwweg).",
        "seen": "Ik zie hem.",
        "good": "Goede plek, na {seconds} s.",
        "crosses": "[green]+[/] waar ik hem wil\n[blue]+[/] waar ik hem zie",
        "keys_visitor": "Een gesimuleerde bezoeker schuift de metallofoon zoals ik vraag: kijk maar. Esc stopt.",
        "keys_sim": "[b]Toetsen[/b] ←→↑↓ schuif de metallofoon  [ ] draai hem  Enter: de knop op mijn hoofd",
        "keys_nao": "[b]Toetsen[/b] Enter: de knop op mijn hoofd (of raak hem aan)",
        "said": "[b]Wat ik zei[/b]",
        "beaters_please": "De stokjes, alsjeblieft.",
        "beaters": "[b]Stokjes[/b]",
        "aim": "[b]Mikken[/b]",
        "heads": "[yellow]o[/] kop gezien  [red]o[/] waar ik hem verwacht",
        "left": "links",
        "right": "rechts",
        "asked": "[b]gevraagd[/b]",
        "held_wrong": "[b]verkeerd vast: opnieuw gevraagd[/b]",
        "in_hand": "in mijn hand ✔",
        "aim_ok": "Ik mik goed.",
        "aim_rough": "Zo goed als ik kon zien gemikt: ik luister naar elke noot.",
        "which_song": "Welk liedje zal ik spelen?",
        "not_for": "Nog {n} liedjes hebben staven nodig die de {instrument} niet heeft (`nao-guide songs list` "
                   "zegt welke).",
        "col_song": "Liedje",
        "col_by": "Van",
        "col_length": "Duur",
        "ready": "Klaar: kies een liedje en druk op Enter.",
        "next": "hierna: [b]{title}[/b]",
        "note": "noot {n} van {total}: {name}",
        "still_playing": "Ik speel nog: druk eerst op Esc om te stoppen.",
        "another": "{text}  Nog een liedje kiezen?",
        "stopped": "Gestopt",
        "over": "De sessie is voorbij",
        "again": "{why}. Ctrl+R begint opnieuw.",
    },
}


def word(lang: str, key: str, **fields: object) -> str:
    """The screen text `key` in `lang` (English for a language without it), with its fields filled in."""
    table = WORDS.get(lang, WORDS["en"])
    text = table.get(key, WORDS["en"][key])
    return text.format(**fields) if fields else text
