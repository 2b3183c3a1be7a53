"""Parsing of the non-geometric answers: yes/no verdicts, goal profiles, relations.

Same rules as ``parse.py`` (whose JSON extraction this uses): tolerant of
fences and prose, :class:`ParseError` with a readable reason when unreadable.
"""

from __future__ import annotations

import re
from typing import Any

from navcore.types import RELATIONS, ContextRelation, Relation, TargetProfile, Verdict
from navcore.vlm.parse import ParseError, as_number, extract_json, snippet

_YES_NO_START = re.compile(r"^[\W_]*(yes|no)\b", re.IGNORECASE)
_YES_NO_KEYED = re.compile(r"\b(?:answer|verdict)\b\W{0,4}(yes|no)\b", re.IGNORECASE)

# Synonyms models use for our four relations.
_RELATION_WORDS = {
    "on": "on", "on top of": "on", "on_top_of": "on", "atop": "on", "above": "on",
    "under": "under", "below": "under", "beneath": "under", "underneath": "under",
    "next to": "next to", "next_to": "next to", "beside": "next to", "near": "next to",
    "by": "next to", "adjacent to": "next to", "close to": "next to",
    "in": "in", "inside": "in", "within": "in", "in front of": None, "behind": None,
}


def _answer_word(v: Any) -> str | None:
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, str):
        m = _YES_NO_START.match(v)
        if m:
            return m.group(1).lower()
        if v.strip().lower() in ("true", "match", "present"):
            return "yes"
        if v.strip().lower() in ("false", "mismatch", "absent", "not present"):
            return "no"
    return None


def parse_verdict(text: str) -> Verdict:
    """A yes/no answer from JSON (``answer``/``verdict``/``match``...) or plain "Yes."/"No,".

    Raises :class:`ParseError` for prose without a yes or no (e.g. a refusal).
    """
    if text is None or not text.strip():
        raise ParseError("empty answer")
    try:
        value = extract_json(text)
    except ParseError:
        value = None
    if isinstance(value, list) and value and isinstance(value[0], dict):
        value = value[0]
    if isinstance(value, dict):
        for key in ("answer", "verdict", "match", "present", "is_target", "result", "same_instance"):
            if key in value:
                word = _answer_word(value[key])
                if word:
                    conf = value.get("confidence", 1.0)
                    try:
                        conf = min(max(as_number(conf), 0.0), 1.0)
                    except ParseError:
                        conf = 1.0
                    return Verdict(word, conf, str(value.get("reason", ""))[:500])
        raise ParseError(f"JSON without a yes/no answer: {snippet(text)!r}")
    stripped = text.strip()
    m = _YES_NO_START.match(stripped) or _YES_NO_KEYED.search(stripped)
    if m:
        return Verdict(m.group(1).lower(), 1.0, stripped[:500])
    raise ParseError(f"no yes/no in answer: {snippet(text)!r}")


# ------------------------------------------------------------------ goals and relations


def normalize_relation(word: str) -> str | None:
    """A model's relation word -> one of ``RELATIONS``, or None if it is none of them."""
    w = " ".join(str(word).lower().replace("_", " ").split())
    if w in RELATIONS:
        return w
    return _RELATION_WORDS.get(w)


def _clean_word(v: Any) -> str:
    return " ".join(str(v).strip().lower().split()) if v is not None else ""


def parse_profile(text: str) -> TargetProfile:
    """A goal-parsing answer -> :class:`TargetProfile`. Raises :class:`ParseError`."""
    value = extract_json(text)
    if isinstance(value, list) and value and isinstance(value[0], dict):
        value = value[0]
    if not isinstance(value, dict):
        raise ParseError(f"expected a JSON object with core, got {type(value).__name__}")
    core = _clean_word(value.get("core") or value.get("category") or value.get("object"))
    if not core:
        raise ParseError("answer names no core object")
    attrs_in = value.get("attributes") or {}
    attributes: dict[str, str] = {}
    if isinstance(attrs_in, dict):
        for k, v in attrs_in.items():
            word = _clean_word(v)
            if word and word not in ("none", "null", "unknown", "n/a", "unspecified"):
                attributes[_clean_word(k).replace(" ", "_")] = word
    context = []
    ctx_in = value.get("context") or value.get("relations") or []
    if isinstance(ctx_in, list):
        for c in ctx_in:
            if isinstance(c, dict):
                rel = normalize_relation(c.get("relation", ""))
                obj = _clean_word(c.get("object"))
                if rel and obj:
                    context.append(ContextRelation(rel, obj))
    room = _clean_word(value.get("room")).replace(" ", "_") or None
    if room in ("none", "null", "unknown"):
        room = None
    return TargetProfile(core=core, attributes=attributes, context=context, room=room)


def parse_relations(text: str, node_ids: list[str]) -> list[Relation]:
    """A relations answer (subjects/objects as indices into ``node_ids``) -> relations.

    Entries with unknown indices, self-relations or relations outside
    ``RELATIONS`` are dropped. Raises :class:`ParseError` when unreadable.
    """
    value = extract_json(text)
    if isinstance(value, dict):
        value = value.get("relations", value.get("edges"))
    if not isinstance(value, list):
        raise ParseError("expected a relations list")
    out: list[Relation] = []
    for e in value:
        if not isinstance(e, dict):
            continue
        rel = normalize_relation(e.get("relation", e.get("predicate", "")))
        try:
            si, oi = int(as_number(e.get("subject"))), int(as_number(e.get("object")))
        except ParseError:
            continue
        if rel is None or si == oi or not (0 <= si < len(node_ids)) or not (0 <= oi < len(node_ids)):
            continue
        r = Relation(node_ids[si], rel, node_ids[oi])
        if r not in out:
            out.append(r)
    return out
