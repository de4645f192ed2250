"""One entry point for every experiment (issue 19, item 4): ``+exp=NAME`` dispatched to its
runner. The library's ``blfmpc.pipeline.entry`` (its `RUNNERS`, `dispatch`, `available`), under
the name the usage text of ``python -m experiments.run`` gives."""

from blfmpc.pipeline.entry import RUNNERS, available, dispatch, main  # noqa: F401
