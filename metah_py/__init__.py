"""metah-py: provably on-time robot behaviour software."""

__version__ = "0.1.0"
