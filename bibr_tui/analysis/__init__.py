"""Studies of studies: many simulated studies run (study) and read back as the paper's figures (report).

Replications, power by simulation and parameter sweeps need both the simulator and the report, which are
independent siblings one floor down; this package is the floor above them. It imports no Textual.
"""
