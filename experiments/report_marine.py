"""REPLICATION.md's section "With dynamics and disturbances" (issue 12): the library's
``blfmpc.pipeline.report_marine`` (loading results/marine/metrics.json, the diagnosis of each
run's end and the section's Markdown), under the name the modules of experiments/ import it by.
``python -m experiments.report`` writes it into REPLICATION.md."""

from blfmpc.pipeline.report_marine import (ARM_NOTES, CAUSES, EQ_TOL, FIG_SUCCESS, FIG_TRAJ, arm_lines,  # noqa: F401
                                           diagnose, diagnosis_lines, load_marine, marine_section, pairs,
                                           speed_params, standoff_distance, success_lines)


if __name__ == "__main__":
    import sys

    from blfmpc.pipeline.helptext import library_module

    sys.exit(library_module(sys.argv[1:], __doc__, "experiments.report_marine"))
