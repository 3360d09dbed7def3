"""``python -m orchestrator run SCENARIO ...``: the CLI, for ``ray job submit``.

Example::

    ray job submit --working-dir . -- python -m orchestrator run scenarios/paper-s1.yaml

Inside a Ray job ``RAY_ADDRESS`` is set, so the driver joins the cluster.
"""

import sys

from orchestrator.cli import main

if __name__ == "__main__":
    sys.exit(main())
