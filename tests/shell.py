"""A subprocess with this interpreter's bin first on PATH, git's identity set and DVC's analytics
off: what the tests that run `qann`, `git` and `dvc` as a user would share."""

import os
import subprocess
import sys
from pathlib import Path


def run(cmd, cwd, timeout=600) -> subprocess.CompletedProcess:
    env = dict(os.environ, GIT_AUTHOR_NAME="t", GIT_AUTHOR_EMAIL="t@t", GIT_COMMITTER_NAME="t",
               GIT_COMMITTER_EMAIL="t@t", DVC_NO_ANALYTICS="1")
    bindir = str(Path(sys.executable).parent)
    env["PATH"] = bindir + os.pathsep + env.get("PATH", "")
    return subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
