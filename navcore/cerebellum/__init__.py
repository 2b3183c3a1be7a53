"""The cerebellum: a PointNet + SAC local planner for any rectangular robot body.

``planner`` (DRLPlanner, DWAPlanner, StraightPlanner) is what the navigator
uses; ``features`` / ``policy`` are the model; ``maps`` / ``world`` / ``env``
the vectorised training world; ``curriculum`` / ``train`` the SAC trainer;
``dwa`` the classical baseline; ``bench`` the planner benchmark.
See docs/cerebellum.md.
"""
