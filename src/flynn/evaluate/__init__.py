"""Batched lockstep rollouts of policies and the episode metrics."""
