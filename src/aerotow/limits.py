"""The bounds every layer checks its input against, defined once.

Files (the schemas), the command line and the library functions refuse a number beyond these with
one line naming the field; each bound is far beyond any team, room or run this model describes, so
that it only keeps squares, sums, grids and indices from overflowing. Imports nothing.
"""

#: Largest absolute value of any coordinate, force or vector component in a file, beyond any team,
#: room or push this model describes (keeps squares and sums far from overflow).
MAX_COMPONENT = 1e6
#: Largest |normalized coordinate| accepted: a cable 0.06 degrees from the horizontal.
MAX_NORMALIZED = 1e3
#: Largest seed (a signed 64-bit integer, as logs and JSON store it).
MAX_SEED = 2**63 - 1
#: Longest simulated time, s (a day): a scenario's times and ``--duration``.
MAX_TIME = 86_400.0
#: Largest tension bound a limit may hold, N (far beyond any team; keeps its square finite).
MAX_LAMBDA = 1e6
#: Largest separation a limit may hold, m.
MAX_SEPARATION = 1e6
#: Most seeds one ``simulate --seeds`` campaign runs.
MAX_SEEDS = 100_000
#: Most local worker processes of a campaign.
MAX_WORKERS = 1024
