"""The course: build and grade the autograded assignments, and the helpers they call.

The package has one module per job:

* :mod:`navlab.course.otter_tools` — otter-grader tooling: :func:`build_assignment` (``otter
  assign`` into ``course/_build/<name>/``: ``student/<name>.ipynb``, ``autograder/<name>.ipynb``
  and the autograder zip), :func:`locate_build`, :func:`grade` (``otter run``, offline: no Docker,
  no PDF) and :func:`notebook_grader` (a student copy's ``grader``; without otter-grader a
  stand-in whose ``grader.check`` cells say that the public tests were skipped);
* :mod:`navlab.course.leaks` — the leak check: walks a master notebook
  (:func:`master_secrets`, :func:`master_tests`, :func:`run_master_test`) and refuses a student
  copy holding a hidden test or a solution (:func:`check_student_copy`);
* :mod:`navlab.course.a1_tabular_control` — what A1 calls: :func:`train_with_update` (tabular TD
  control driven by an update function a student writes), :func:`is_implemented`,
  :func:`compare_on_map`, :func:`cliff_side_cells`, :func:`safe_path_effect` (Q5's grade);
* :mod:`navlab.course.a2_reward_design` — what A2 calls: :data:`CA1_TARGET`,
  :func:`evaluate_pretrained`, :func:`pretrained_grid_table`, :func:`term_is_implemented`,
  :func:`shaped_env`, :func:`finetune_with_term` and its control run :func:`finetune_control` (the wrapper is
  :class:`navlab.envs.wrappers.ShapedReward`);
* :mod:`navlab.course.command` — the command line::

    python -m navlab.course build [--out course/_build] [--run-tests] [NAME ...]
    python -m navlab.course grade SUBMISSION.ipynb --assignment NAME [--build course/_build]
    python -m navlab.course check NAME [--build course/_build]     # no hidden test / solution leaked

  (``navlab course ...`` is the same; ``make assignments`` runs the first.)

Every public name is importable from ``navlab.course`` itself, which is what the assignments use.
otter is an instructor's tool: it comes with the ``course`` extra (``pip install -e '.[course]'``).
"""

from navlab.course.a1_tabular_control import (UpdateFn, cliff_side_cells, compare_on_map, is_implemented, safe_path_effect,
                                             train_with_update)
from navlab.course.a2_reward_design import (
    CA1_TARGET,
    RewardTarget,
    ShapedReward,
    TermFn,
    evaluate_pretrained,
    finetune_control,
    finetune_with_term,
    grid_name,
    kit_metrics,
    pretrained_grid_table,
    shaped_env,
    term_is_implemented,
)
from navlab.course.command import main
from navlab.course.leaks import MasterCell, check_student_copy, master_secrets, master_tests, run_master_test, walk_master
from navlab.course.otter_tools import (
    ASSIGNMENTS_DIR,
    BUILD_DIR,
    COURSE_DIR,
    BuiltAssignment,
    CourseError,
    GradeReport,
    build_assignment,
    build_assignments,
    grade,
    list_assignments,
    locate_build,
    master_notebook,
    notebook_grader,
    parse_results,
)

__all__ = [
    "ASSIGNMENTS_DIR", "BUILD_DIR", "CA1_TARGET", "COURSE_DIR", "BuiltAssignment", "CourseError", "GradeReport",
    "MasterCell", "RewardTarget", "ShapedReward", "TermFn", "UpdateFn", "build_assignment", "build_assignments",
    "check_student_copy", "cliff_side_cells", "compare_on_map", "evaluate_pretrained", "finetune_with_term", "grade",
    "grid_name", "is_implemented", "kit_metrics", "list_assignments", "locate_build", "main", "master_notebook",
    "master_secrets", "master_tests", "notebook_grader", "parse_results", "pretrained_grid_table", "run_master_test",
    "safe_path_effect", "finetune_control",
    "shaped_env", "term_is_implemented", "train_with_update", "walk_master",
]
