"""``--help`` for the checkout's entry points: the library's ``blfmpc.pipeline.helptext``."""

from blfmpc.pipeline.helptext import answer_help, library_module  # noqa: F401
