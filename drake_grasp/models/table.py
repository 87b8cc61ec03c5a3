"""The table: a box whose top face is the world's z = 0 plane (m); ``table/README.md``."""

TABLE = dict(size=(1.4, 1.4, 0.05), centre=(0.45, 0.0, -0.025))
