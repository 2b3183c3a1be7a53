"""The simulated VLM: the six calls of the VLM protocol answered from ground truth,
with an explicit, documented, seeded error model (``navcore/sim/vlm_presets.py``).

It sees what a real model would be shown (images as arrays) and looks them up
in the world's :class:`GroundTruth` (a registered frame, a crop sliced out of
one, or a goal image). Its answers go through the same prompt ids, the same
JSON shapes (``raw_text``) and the same safe results on failure as the real
backends, so the cerebrum cannot tell them apart. Latency is modelled and
reported (``simulated_latency=True``); it is never waited for unless
``real_time=True``.

Error model, in one place (numbers in :class:`SimVLMConfig`):

- detect: recall ``recall_max`` for objects filling at least ``area_full``
  of the image, falling as ``(area/area_full)^area_exponent`` below, times
  ``1 - occlusion_weight * hidden fraction``; box edges jittered; look-alike
  categories relabelled; an occasional hallucinated box.
- attributes are perceived wrong at ``attribute_error`` (a share of those
  mistakes repeats for the same object: a model that sees a navy sofa as
  black does so again from the next view).
- stage 1: false positives/negatives at ``stage1_fp``/``stage1_fn``
  (a look-alike in view counts as the target at ``lookalike_confusion``).
- stage 2: reads category, perceived attributes, context relations, room
  (and, for image goals, whether it is the instance of the reference image);
  a mismatching distractor is still accepted at ``stage2_distractor_accept``.
- goals: text parsed by a grammar for our generated descriptions, then one
  attribute corrupted at ``goal_attribute_error``; reference images described
  from the instance they show, with perception errors.
- waypoints: visible floor scored by a room-category prior table and doorways
  into unvisited rooms; none at ``waypoint_none``, a floor point that ignores
  the prior at ``waypoint_misdirect``.
"""

from __future__ import annotations

import json
import threading
import time

import numpy as np

from navcore.sim.truth import FrameTruth, GroundTruth
from navcore.sim.vlm_perception import (
    ALL_WORDS,
    Vocabulary,
    canon,
    dominant_instance,
    label_of,
    object_attributes,
    pair_relations,
    parse_text_goal,
    relation_holds,
    same_category,
    visible_fraction,
    visible_objects,
    wrong_value,
)
from navcore.sim.vlm_presets import (
    LOOKALIKES,
    SimVLMConfig,
    resolve_preset,
)
from navcore.sim.vlm_waypoints import choose_waypoint
from navcore.types import (
    RELATIONS,
    ContextRelation,
    Detection,
    Goal,
    Relation,
    SemanticNode,
    TargetProfile,
    Verdict,
    VLMCall,
)
from navcore.vlm import prompts
from navcore.vlm.client import category_profile, check_text_goal, to_model_box

_ATTR_CODES = {"color": 1, "material": 2, "size": 3}


class SimulatedVLM:
    """A VLM that answers from the simulator's truth with a seeded error model."""

    name = "sim"

    def __init__(self, truth: GroundTruth, preset: str | SimVLMConfig = "default", seed: int = 0,
                 real_time: bool = False) -> None:
        self.truth = truth
        self.preset, self.config = resolve_preset(preset)
        self.model = f"sim:{self.preset}"
        self.seed = int(seed)
        self.real_time = real_time
        self._rng = np.random.default_rng(self.seed)
        self._lock = threading.Lock()
        self.vocab = Vocabulary.of(truth)
        self._stats_cache: list[tuple[np.ndarray, dict]] = []
        # The truth keeps only recent frames; a mission's reference image must
        # stay readable for every stage-2 check, so remember what it showed.
        self._goal_images: list[tuple[np.ndarray, int]] = []

    @property
    def available(self) -> bool:
        return True

    # ---------------------------------------------------------------- plumbing
    def _chance(self, p: float) -> bool:
        return p > 0 and self._rng.random() < p

    def _record(self, prompt: prompts.Prompt, answer: dict | list, n_images: int, image_px: int,
                error: str | None = None) -> VLMCall:
        raw = json.dumps(answer)
        tokens_out = max(1, len(raw) // 4)  # ~4 characters per token
        tokens_in = len(prompt.text) // 4 + n_images * max(1, image_px // 1024)  # one token per 32x32 patch
        c = self.config
        latency = c.latency_base_s + c.latency_per_image_s * n_images + c.latency_per_token_s * tokens_out
        if c.latency_jitter_s > 0:
            latency += float(self._rng.normal(0.0, c.latency_jitter_s))
        latency = max(c.latency_min_s, latency)
        if c.latency_max_s > 0:
            latency = min(c.latency_max_s, latency)
        latency = max(0.0, latency)
        if self.real_time and latency > 0:
            time.sleep(latency)
        return VLMCall(backend=self.name, model=self.model, prompt_id=prompt.prompt_id,
                       prompt_version=prompt.version, latency_s=latency, simulated_latency=True,
                       tokens_in=tokens_in, tokens_out=tokens_out, raw_text=raw if error is None else "",
                       error=error, started_at=time.time())

    def _unknown_image(self, prompt: prompts.Prompt, n_images: int) -> VLMCall:
        return self._record(prompt, {}, n_images, 0, error="image not known to the simulator's ground truth "
                            "(pass frames as observed, or crops sliced from them)")

    def _stats(self, ft: FrameTruth) -> dict:
        # detect and verify_scene usually see the same frame: keep a few stats
        for ids, stats in self._stats_cache:
            if ids is ft.instance_ids:
                return stats
        stats = visible_objects(ft)
        self._stats_cache = [(ft.instance_ids, stats)] + self._stats_cache[:3]
        return stats

    def _visibility(self, vis, obj, ft: FrameTruth, image_px: int) -> float:
        """P(the model reports this object): size, occlusion and the recall ceiling."""
        c = self.config
        if vis.pixels < c.min_pixels:
            return 0.0
        frac = vis.pixels / float(image_px)
        size = 1.0 if c.area_full <= 0 else min(1.0, frac / c.area_full) ** c.area_exponent
        hidden = 1.0 - visible_fraction(vis, obj, ft) if c.occlusion_weight > 0 else 0.0
        return c.recall_max * size * (1.0 - c.occlusion_weight * hidden)

    def _perceive(self, obj, kind: str) -> str:
        """An attribute as the model sees it (with persistent and per-call mistakes)."""
        true_value = object_attributes(obj)[kind]
        c = self.config
        if c.attribute_error <= 0:
            return true_value
        p_sys = c.attribute_error * c.attribute_persistence
        sys_rng = np.random.default_rng([self.seed, obj.instance_id, _ATTR_CODES.get(kind, 0)])
        if sys_rng.random() < p_sys:
            return wrong_value(kind, true_value, self.vocab, sys_rng)
        p_call = (c.attribute_error - p_sys) / max(1e-9, 1.0 - p_sys)
        if self._chance(p_call):
            return wrong_value(kind, true_value, self.vocab, self._rng)
        return true_value

    def _confuse(self, category: str) -> str:
        alts = LOOKALIKES.get(category)
        if alts and self._chance(self.config.lookalike_confusion):
            return str(self._rng.choice(alts))
        return category

    # ---------------------------------------------------------------- goals
    def parse_goal(self, goal: Goal) -> tuple[TargetProfile, VLMCall]:
        goal.validate()
        with self._lock:
            if goal.kind == "category":
                profile = category_profile(goal.category or "")
                prompt = prompts.goal_category_prompt(profile.core)
                return profile, self._record(prompt, _profile_json(profile), 0, 0)
            if goal.kind == "text":
                text = check_text_goal(goal.text or "")
                prompt = prompts.goal_text_prompt(text)
                profile = parse_text_goal(text, self.vocab)
                self._corrupt_goal(profile)
                return profile, self._record(prompt, _profile_json(profile), 0, 0)
            prompt = prompts.goal_image_prompt()
            image = goal.image
            ft = self.truth.lookup(image)
            iid = dominant_instance(ft) if ft is not None else None
            obj = self.truth.object(iid) if iid is not None else None
            if obj is not None:
                self._goal_images = [(image, obj.instance_id)] + self._goal_images[:3]
            if obj is None:
                call = self._unknown_image(prompt, 1)
                return TargetProfile(core="object", description="reference image (unread)"), call
            category = obj.category
            if self._chance(self.config.goal_image_category_error):
                category = str(self._rng.choice(LOOKALIKES.get(category, (category,))))
            attrs = {"color": self._perceive(obj, "color"), "material": self._perceive(obj, "material")}
            context = []
            visible = set(self._stats(ft))
            for other in self.truth.objects:
                if other.instance_id in visible and other.instance_id != obj.instance_id:
                    for rel in pair_relations(obj, other):
                        if rel in ("on", "next to") and not self._chance(self.config.goal_context_drop):
                            context.append(ContextRelation(rel, other.category))
            profile = TargetProfile(core=category, attributes=attrs, context=context[:2])
            profile.description = "reference image: " + profile.summary()
            return profile, self._record(prompt, _profile_json(profile), 1, image.shape[0] * image.shape[1])

    def _corrupt_goal(self, profile: TargetProfile) -> None:
        c = self.config
        if profile.attributes and self._chance(c.goal_attribute_error):
            kind = str(self._rng.choice(sorted(profile.attributes)))
            if self._rng.random() < 0.5:
                del profile.attributes[kind]  # the attribute is lost
            else:
                profile.attributes[kind] = wrong_value(kind, profile.attributes[kind], self.vocab, self._rng)
        if profile.context and self._chance(c.goal_context_drop):
            profile.context.pop(int(self._rng.integers(len(profile.context))))
        if profile.room and self._chance(c.goal_context_drop):
            profile.room = None

    # ---------------------------------------------------------------- detection
    def detect(self, image: np.ndarray, profile: TargetProfile) -> tuple[list[Detection], VLMCall]:
        prompt = prompts.detect_prompt(profile, "rel1000")
        with self._lock:
            ft = self.truth.lookup(image)
            if ft is None:
                return [], self._unknown_image(prompt, 1)
            h, w = ft.instance_ids.shape
            wanted = [profile.core] + [r.object for r in profile.context]
            everything = canon(profile.core) in ALL_WORDS
            c = self.config
            dets: list[Detection] = []
            for iid, vis in self._stats(ft).items():
                obj = self.truth.object(iid)
                if obj is None:
                    continue
                # the label first: only objects reported under a queried name need a mask
                said = self._confuse(obj.category)
                label = label_of(said) if everything else next((q for q in wanted if same_category(q, said)), None)
                if label is None:
                    continue
                p = self._visibility(vis, obj, ft, h * w)
                if p <= 0 or self._rng.random() >= p:
                    continue
                box = self._jitter(vis.box, w, h)
                if box is None:
                    continue
                score = float(np.clip(0.55 + 0.4 * p + self._rng.normal(0, 0.05), 0.05, 1.0))
                dets.append(Detection(box, label, round(score, 3)))
            if not everything and self._chance(c.spurious_detection):
                dets.append(self._hallucinate(profile.core, w, h))
            answer = {"detections": [
                {"label": d.label, "bbox_2d": [round(d.box[0] * 1000 / w), round(d.box[1] * 1000 / h),
                                              round(d.box[2] * 1000 / w), round(d.box[3] * 1000 / h)],
                 "score": d.score} for d in dets]}
            return dets, self._record(prompt, answer, 1, h * w)

    def _jitter(self, box, w: int, h: int):
        j = self.config.box_jitter
        x1, y1, x2, y2 = box
        if j > 0:
            bw, bh = x2 - x1, y2 - y1
            n = self._rng.normal(0.0, j, 4)
            x1, x2 = x1 + n[0] * bw, x2 + n[2] * bw
            y1, y2 = y1 + n[1] * bh, y2 + n[3] * bh
        x1, x2 = sorted((min(max(x1, 0.0), w), min(max(x2, 0.0), w)))
        y1, y2 = sorted((min(max(y1, 0.0), h), min(max(y2, 0.0), h)))
        if x2 - x1 < 1 or y2 - y1 < 1:
            return None
        return (float(x1), float(y1), float(x2), float(y2))

    def _hallucinate(self, label: str, w: int, h: int) -> Detection:
        bw, bh = self._rng.uniform(0.05, 0.3) * w, self._rng.uniform(0.05, 0.3) * h
        x1, y1 = self._rng.uniform(0, w - bw), self._rng.uniform(0, h - bh)
        return Detection((float(x1), float(y1), float(x1 + bw), float(y1 + bh)), label,
                         round(float(self._rng.uniform(0.3, 0.7)), 3))

    # ---------------------------------------------------------------- verification
    def verify_scene(self, image: np.ndarray, profile: TargetProfile) -> tuple[Verdict, VLMCall]:
        prompt = prompts.verify_scene_prompt(profile)
        with self._lock:
            ft = self.truth.lookup(image)
            if ft is None:
                call = self._unknown_image(prompt, 1)
                return Verdict("unknown", 0.0, call.error or ""), call
            h, w = ft.instance_ids.shape
            c = self.config
            best_p, lookalike = 0.0, False
            for iid, vis in self._stats(ft).items():
                obj = self.truth.object(iid)
                if obj is None or vis.pixels < c.min_pixels:
                    continue
                if same_category(obj.category, profile.core):
                    frac = vis.pixels / float(h * w)
                    size = 1.0 if c.area_full <= 0 else min(1.0, frac / c.area_full) ** (c.area_exponent / 2)
                    best_p = max(best_p, (1.0 - c.stage1_fn) * size)
                elif any(same_category(a, profile.core) for a in LOOKALIKES.get(obj.category, ())):
                    lookalike = True
            if best_p > 0:
                yes = self._rng.random() < best_p
                reason = f"a {label_of(canon(profile.core))} is visible" if yes else "I do not see it"
            else:
                p_fp = max(c.stage1_fp, c.lookalike_confusion if lookalike else 0.0)
                yes = self._chance(p_fp)
                reason = f"there seems to be a {label_of(canon(profile.core))}" if yes else "it is not in view"
            v = Verdict("yes" if yes else "no", 0.8 if yes else 0.7, reason)
            return v, self._record(prompt, {"answer": v.answer, "reason": v.reason, "confidence": v.confidence},
                                   1, h * w)

    def verify_instance(self, crop: np.ndarray, profile: TargetProfile,
                        goal_image: np.ndarray | None = None) -> tuple[Verdict, VLMCall]:
        prompt = prompts.verify_instance_prompt(profile, goal_image is not None)
        n_images = 1 if goal_image is None else 2
        with self._lock:
            ft = self.truth.lookup(crop)
            if ft is None:
                call = self._unknown_image(prompt, n_images)
                return Verdict("unknown", 0.0, call.error or ""), call
            h, w = ft.instance_ids.shape
            p_yes, reason = self._instance_p_yes(ft, profile, goal_image)
            yes = self._rng.random() < p_yes
            v = Verdict("yes" if yes else "no", 0.8, reason if not yes else "it matches the description")
            return v, self._record(prompt, {"answer": v.answer, "reason": v.reason, "confidence": v.confidence},
                                   n_images, h * w)

    def _instance_p_yes(self, ft: FrameTruth, profile: TargetProfile, goal_image) -> tuple[float, str]:
        c = self.config
        iid = dominant_instance(ft)
        obj = self.truth.object(iid) if iid is not None else None
        if obj is None:
            return c.stage2_wrong_category_accept, "there is no object in the crop"
        if not same_category(obj.category, profile.core):
            if any(same_category(a, profile.core) for a in LOOKALIKES.get(obj.category, ())):
                return max(c.stage2_wrong_category_accept, c.lookalike_confusion), f"it is a {label_of(obj.category)}"
            return c.stage2_wrong_category_accept, f"it is a {label_of(obj.category)}"
        if goal_image is not None:
            goal_obj = self._goal_object(goal_image)
            if goal_obj is not None:
                if goal_obj.instance_id == obj.instance_id:
                    return 1.0 - c.stage2_fn, "same object"
                looks_same = all(self._perceive(obj, k) == self._perceive(goal_obj, k) for k in ("color", "material"))
                if looks_same:
                    return c.stage2_twin_accept, "a very similar object, perhaps another one"
                return c.stage2_distractor_accept, "a different object of the same kind"
        for kind, wanted in profile.attributes.items():
            if kind in _ATTR_CODES and self._perceive(obj, kind) != wanted:
                return c.stage2_distractor_accept, f"its {kind} is not {wanted}"
        for rel in profile.context:
            if not relation_holds(self.truth, obj, rel):
                return c.stage2_distractor_accept, f"it is not {rel.relation} a {rel.object}"
        if profile.room and self.truth.room_type(obj.room_id) != canon(profile.room):
            return c.stage2_distractor_accept, f"it is not in the {label_of(canon(profile.room))}"
        return 1.0 - c.stage2_fn, "it matches"

    def _goal_object(self, goal_image: np.ndarray):
        for img, iid in self._goal_images:
            if img is goal_image or (img.shape == goal_image.shape and np.array_equal(img, goal_image)):
                return self.truth.object(iid)
        gt = self.truth.lookup(goal_image)
        gid = dominant_instance(gt) if gt is not None else None
        return self.truth.object(gid) if gid is not None else None

    # ---------------------------------------------------------------- waypoints
    def propose_waypoint(self, image: np.ndarray, profile: TargetProfile) -> tuple[tuple[float, float] | None, VLMCall]:
        prompt = prompts.waypoint_prompt(profile, "rel1000")
        with self._lock:
            ft = self.truth.lookup(image)
            if ft is None:
                return None, self._unknown_image(prompt, 1)
            h, w = ft.instance_ids.shape
            point = choose_waypoint(ft, self.truth, profile.core, self.config, self._rng)
            if point is None:
                answer = {"waypoint": False, "reason": "no visible floor leads toward it"}
            else:
                answer = {"waypoint": True, "point_2d": [round(point[0] * 1000 / w), round(point[1] * 1000 / h)],
                          "reason": "open floor toward where it usually is"}
            return point, self._record(prompt, answer, 1, h * w)

    # ---------------------------------------------------------------- relations
    def relations(self, image: np.ndarray, nodes: list[tuple[SemanticNode, tuple[float, float, float, float]]]
                  ) -> tuple[list[Relation], VLMCall]:
        ih, iw = image.shape[:2]
        prompt = prompts.relations_prompt([n.label for n, _ in nodes],
                                          [to_model_box(b, iw, ih, "rel1000", (iw, ih)) for _, b in nodes], "rel1000")
        with self._lock:
            if len(nodes) < 2:
                return [], self._record(prompt, {"relations": []}, 0, 0)
            ft = self.truth.lookup(image)
            if ft is None:
                return [], self._unknown_image(prompt, 1)
            h, w = ft.instance_ids.shape
            objs = []
            for _, box in nodes:
                iid = dominant_instance(ft, box)
                objs.append(self.truth.object(iid) if iid is not None else None)
            rels: list[tuple[int, str, int]] = []
            for i, a in enumerate(objs):
                for j, b in enumerate(objs):
                    if i == j or a is None or b is None or a.instance_id == b.instance_id:
                        continue
                    for rel in pair_relations(a, b):
                        if rel == "next to" and j < i:
                            continue  # symmetric: once per pair
                        if not self._chance(self.config.relation_drop):
                            rels.append((i, rel, j))
            if self._chance(self.config.relation_spurious):
                i, j = self._rng.choice(len(nodes), 2, replace=False)
                made_up = (int(i), str(self._rng.choice(RELATIONS)), int(j))
                if made_up not in rels:
                    rels.append(made_up)
            out = [Relation(nodes[i][0].node_id, r, nodes[j][0].node_id) for i, r, j in rels]
            answer = {"relations": [{"subject": i, "relation": r, "object": j} for i, r, j in rels]}
            return out, self._record(prompt, answer, 1, h * w)


def _profile_json(p: TargetProfile) -> dict:
    return {"core": p.core, "attributes": dict(p.attributes),
            "context": [{"relation": r.relation, "object": r.object} for r in p.context], "room": p.room or ""}
