"""``python -m cbv_cosim.paper``: ``cbv paper`` on its own, with the CLI's one-line
errors and exit statuses."""

import sys

from cbv_cosim.cli import main

main(["paper", *sys.argv[1:]])
