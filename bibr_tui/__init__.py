"""bibr-tui: teach two agents a bilateral GridWorld task by demonstration.

Reproduces the study software of Chen et al., "An Algorithm and User Study for
Teaching Bilateral Manipulation via Iterated Best Response Demonstrations"
(IEEE CASE 2017).
"""

__version__ = "0.1.0.dev0"
