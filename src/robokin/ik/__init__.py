"""Inverse kinematics, one module per concept.

- :mod:`~robokin.ik.solve`: dispatch (which solver answers a target) and the fast path of the
  common closed-form call; ``Robot.ik``, ``ik_numeric``, ``ik_numeric_batch`` and ``ik_batch`` call it;
- :mod:`~robokin.ik.targets`: what a user passed as a target, as a task (``mask``) and flat numbers;
- :mod:`~robokin.ik.settings`: :class:`~robokin.ik.settings.NumericOptions` (the numeric options,
  their defaults and checks) and the constants of the iteration;
- :mod:`~robokin.ik.analytic` and :mod:`~robokin.ik.pose_closed_form`: the closed forms of the yaw +
  three-pitch family; :mod:`~robokin.ik.result`: their results;
- :mod:`~robokin.ik.numeric` (one target), :mod:`~robokin.ik.numeric_batch` (many),
  :mod:`~robokin.ik.numeric_result`, :mod:`~robokin.ik.problem` (a robot prepared for them),
  :mod:`~robokin.ik.residual`, :mod:`~robokin.ik.starts`: the numeric solver;
- :mod:`~robokin.ik.lm_codegen` and :mod:`~robokin.ik.lm_loop_codegen`: code generators (run when a
  robot's solver is first needed) writing its kernel, LDL^T solve and Levenberg-Marquardt loop.
"""
