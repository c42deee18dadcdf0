"""The privileged teacher: VFH* planning, a PID heading follower, collision recovery, and the
exact shortest path used as SPL's optimal length."""
