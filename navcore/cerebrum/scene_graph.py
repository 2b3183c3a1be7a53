"""The semantic scene graph: semantic nodes, relation edges from the VLM, rooms.

Edges come from ``vlm.relations`` over the nodes visible in one frame; the
graph also keeps geometric evidence (two nodes within ``near_radius`` are
"next to" each other; a node above another's footprint is "on" it), because a
VLM asked about one frame sees only part of the room.

Text goals with context ("the lamp next to the bed") use
:meth:`SceneGraph.context_check` in stage 2: a candidate is *contradicted*
only when the graph positively knows the context object elsewhere -- nodes of
that label exist, none is related to or near the candidate, and the candidate
has been seen with its neighbours. Everything else is *unknown*, and the VLM's
stage-2 answer decides alone.
"""

from __future__ import annotations

import math
from typing import Literal

from navcore.cerebrum.semantic import label_matches
from navcore.events import GraphEdge, GraphNode, SceneGraphData
from navcore.types import Relation, SemanticNode, TargetProfile

ContextVerdict = Literal["supported", "contradicted", "unknown"]


class SceneGraph:
    def __init__(self, nodes: dict[str, SemanticNode], near_radius: float = 1.5) -> None:
        self.nodes = nodes  # shared with the semantic map
        self.edges: set[Relation] = set()
        self.near_radius = near_radius  # m; "next to" in a house is within about a body length

    def add_relations(self, relations: list[Relation]) -> int:
        """Add VLM relation edges between known node ids; returns how many were new."""
        before = len(self.edges)
        for r in relations:
            if r.subject in self.nodes and r.object in self.nodes and r.subject != r.object:
                self.edges.add(Relation(r.subject, r.relation.strip().lower(), r.object))
        return len(self.edges) - before

    def _dist(self, a: SemanticNode, b: SemanticNode) -> float:
        return math.hypot(a.position[0] - b.position[0], a.position[1] - b.position[1])

    def related(self, node_id: str) -> list[tuple[str, SemanticNode]]:
        out = []
        for e in self.edges:
            if e.subject == node_id and e.object in self.nodes:
                out.append((e.relation, self.nodes[e.object]))
            elif e.object == node_id and e.subject in self.nodes:
                out.append((e.relation, self.nodes[e.subject]))
        return out

    def context_check(self, node: SemanticNode, profile: TargetProfile) -> tuple[ContextVerdict, str]:
        """Does the graph support the goal's context relations for this candidate?"""
        if not profile.context:
            return "unknown", "the goal names no context"
        reasons = []
        verdict: ContextVerdict = "supported"
        for ctx in profile.context:
            others = [n for n in self.nodes.values() if n.node_id != node.node_id and label_matches(n.label, ctx.object)
                      and n.state not in ("blacklisted",)]
            edge = any(label_matches(o.label, ctx.object) for _, o in self.related(node.node_id))
            near = [o for o in others if self._dist(node, o) <= self.near_radius + 0.5 * max(node.extent[0], o.extent[0])]
            if edge or near:
                reasons.append(f"{ctx.relation} {ctx.object}: seen beside it")
                continue
            far = [o for o in others if self._dist(node, o) > 2 * self.near_radius]
            if far and len(node.views) >= 2:
                verdict = "contradicted"
                reasons.append(f"{ctx.relation} {ctx.object}: the {ctx.object} in the map is {min(self._dist(node, o) for o in far):.1f} m away")
            elif verdict == "supported":
                verdict = "unknown"
                reasons.append(f"{ctx.relation} {ctx.object}: not seen yet")
        return verdict, "; ".join(reasons)

    def to_event(self) -> SceneGraphData:
        return SceneGraphData(
            nodes=[GraphNode(id=n.node_id, label=n.label, x=n.position[0], y=n.position[1], z=n.position[2],
                             state=n.state, room=n.room) for n in self.nodes.values()],
            edges=[GraphEdge(subject=e.subject, relation=e.relation, object=e.object) for e in sorted(
                self.edges, key=lambda e: (e.subject, e.relation, e.object))],
        )
