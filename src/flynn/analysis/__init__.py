"""Tables, figures and the internal-state analysis."""
