"""Evaluation: a policy's fixed episodes in lockstep, their metrics, and the statistics of the
table built from them."""
