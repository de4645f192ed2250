"""Shared command-line plumbing of the entry points: the library's ``blfmpc.pipeline.cli``
(``main_with``, one-line errors, exit codes, ``--help``), under the name the modules of
experiments/ import it by."""

from blfmpc.pipeline.cli import (ADDABLE, EXIT_CONFIG, EXIT_INTERRUPTED, EXIT_IO, EXIT_OK,  # noqa: F401
                                 HYDRA_QUIET, VALUE_CHARS, Override, check_overrides, composition_error,
                                 format_error, launch, load_table_metrics, main_with, one_line, parse_no_args, path_argument,
                                 quiet_warnings, report, short, sweep)
