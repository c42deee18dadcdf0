"""DAgger: collect episodes with teacher-student mixing and noise, cut behaviour chunks,
sample them balanced, train every model on its cumulative pool."""
