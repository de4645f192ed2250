"""Compact summaries for ``dvc metrics show``, one small JSON file per row: the library's
``blfmpc.pipeline.summary`` (its module text describes the rows), under the name the modules of
experiments/ import it by."""

from blfmpc.pipeline.summary import (COLUMNS, STALE, interpretation_rows, run_row, stage_rows,  # noqa: F401
                                     table_row, table_rows)


if __name__ == "__main__":
    import sys

    from blfmpc.pipeline.helptext import library_module

    sys.exit(library_module(sys.argv[1:], __doc__, "experiments.summary"))
