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
* :mod:`navlab.course.grading` — what the training-graded assignments share:
  :class:`TrainingTarget` (a student's training result over seeds against a threshold, by
  :func:`navlab.claims.above`) and :func:`own_code_problems` (an answer must not be the kit's);
* :mod:`navlab.course.a3_dqn` — what A3 (DQN on chapter 02's forest) calls: :func:`a3_env`,
  :class:`DQNSettings`, :data:`A3_SETTINGS`, :func:`make_q_network`, :func:`obs_tensor`,
  :func:`evaluate_q_network`, :func:`random_policy_returns`, :data:`A3_TARGET`, :func:`grade_dqn_training`;
* :mod:`navlab.course.a4_actor_critic` — what A4 (actor-critic on chapter 03's city) calls:
  :func:`a4_env`, :class:`A2CSettings`, :data:`A4_SETTINGS`, :func:`make_actor`, :func:`make_critic`,
  :func:`evaluate_actor`, :func:`random_policy_score`, :data:`A4_TARGET`, :func:`grade_a2c_training`;
* :mod:`navlab.course.a5_servoing` — what A5 (classic IBVS and DDPG on chapter 05's servo world)
  calls: :data:`A5_GAINS`, :data:`A5_STEP_STARTS`, :data:`A5_MAX_PO`, :data:`A5_BAND`,
  :func:`step_response` (part 1); :func:`a5_env`, :class:`DDPGSettings`, :data:`A5_SETTINGS`,
  :func:`make_servo_actor`, :func:`make_servo_critic`, :func:`evaluate_servo_actor`,
  :func:`servo_random_score`, :data:`A5_TARGET`, :func:`grade_ddpg_training` (part 2);
* :mod:`navlab.course.a6_safersac` — what A6 (SAC with the AASP on chapter 06's navigation task) calls:
  :func:`a6_env` (:class:`A6NavEnv`), :func:`a6_lidar_zones`, :data:`A6_THETA_OBS`, :data:`A6_DT`,
  :data:`A6_V_BASE`, :data:`A6_OMEGA_BASE`, :class:`SACSettings`, :data:`A6_SETTINGS`, :func:`make_sac_actor`,
  :func:`make_sac_critic`, :func:`a6_reference_command`, :func:`evaluate_sac_actor`, :func:`a6_random_score`,
  :data:`A6_TARGET`, :func:`grade_sac_training`;
* :mod:`navlab.course.command` — the command line::

    python -m navlab.course build [--out course/_build] [--run-tests] [NAME ...]
    python -m navlab.course grade SUBMISSION.ipynb --assignment NAME [--build course/_build]
    python -m navlab.course check NAME [--build course/_build]     # no hidden test / solution leaked

  (``navlab course ...`` is the same; ``make assignments`` runs the first.)

Every public name is importable from ``navlab.course`` itself, which is what the assignments use.
otter is an instructor's tool: it comes with the ``course`` extra (``pip install -e '.[course]'``).
"""

# Every public name is importable from navlab.course, but a module is imported only when one of its names is first
# asked for (PEP 562): A1's kernels then never import torch for A6, and `otter run` / `navlab course build` load
# only otter_tools. Measured on the 2-core box: `import navlab.course` took 1.65 CPU-s with the six assignments
# imported eagerly; a kernel of A1 imported torch, Stable-Baselines3 and the SaferSAC agent for nothing.
_SOURCES: dict[str, tuple[str, ...]] = {
    "a1_tabular_control": ("UpdateFn", "cliff_side_cells", "compare_on_map", "is_implemented", "safe_path_effect",
        "train_with_update"),
    "a2_reward_design": ("CA1_TARGET", "RewardTarget", "ShapedReward", "TermFn", "evaluate_pretrained",
        "fill_evaluation_cache", "finetune_control", "finetune_with_term", "grid_name", "kit_metrics",
        "pretrained_grid_table", "shaped_env", "term_is_implemented"),
    "a3_dqn": ("A3_ENV", "A3_EVAL_STARTS", "A3_SETTINGS", "A3_TARGET", "DQNSettings", "a3_env", "evaluate_q_network",
        "grade_dqn_training", "make_q_network", "obs_tensor", "random_policy_returns"),
    "a4_actor_critic": ("A4_EVAL_EPISODES", "A4_OMEGA", "A4_SETTINGS", "A4_TARGET", "A2CSettings", "a4_env",
        "evaluate_actor", "grade_a2c_training", "make_actor", "make_critic", "random_policy_score"),
    "a5_servoing": ("A5_BAND", "A5_ENV", "A5_EVAL_STARTS", "A5_GAINS", "A5_MAX_PO", "A5_SETTINGS", "A5_STEP_SECONDS",
        "A5_STEP_STARTS", "A5_TARGET", "DDPGSettings", "a5_env", "evaluate_servo_actor", "grade_ddpg_training",
        "make_servo_actor", "make_servo_critic", "servo_random_score", "step_response"),
    "a6_safersac": ("A6_DT", "A6_ENV", "A6_EPS", "A6_EVAL_SEEDS", "A6_OMEGA_BASE", "A6_SETTINGS", "A6_TARGET",
        "A6_THETA_OBS", "A6_V_BASE", "A6NavEnv", "SACSettings", "a6_env", "a6_lidar_zones", "a6_random_score",
        "a6_reference_command", "evaluate_sac_actor", "grade_sac_training", "make_sac_actor", "make_sac_critic"),
    "command": ("main",),
    "grading": ("TrainingTarget", "own_code_problems"),
    "leaks": ("MasterCell", "check_student_copy", "master_secrets", "master_tests", "run_master_test", "walk_master"),
    "otter_tools": ("ASSIGNMENTS_DIR", "BUILD_DIR", "COURSE_DIR", "BuiltAssignment", "CourseError", "GradeReport",
        "build_assignment", "build_assignments", "grade", "list_assignments", "locate_build", "master_notebook",
        "notebook_grader", "parse_results"),
}
_WHERE = {name: module for module, names in _SOURCES.items() for name in names}


def __getattr__(name: str):
    """The public name ``name``, imported from its module on first use (then cached in this module); a submodule
    (``course.a2_reward_design``) is imported as ``import navlab.course.a2_reward_design`` would."""
    import importlib
    import pkgutil

    module = _WHERE.get(name)
    if module is None:
        if name in {m.name for m in pkgutil.iter_modules(__path__)}:  # a submodule, e.g. course.a2_reward_design
            return importlib.import_module(f"navlab.course.{name}")
        raise AttributeError(f"module 'navlab.course' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"navlab.course.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_WHERE))


__all__ = list(_WHERE)
