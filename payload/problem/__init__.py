"""The task and its answer: what every capacity method takes and gives.

:mod:`.task` (the motion and its criterion), :mod:`.default_task` (an arm's task when none is
given), :mod:`.motion_file` (a user's own trajectory), :mod:`.limits` and :mod:`.thermal`
(the joint limits' and the motors' heat verdicts), :mod:`.capacity` and :mod:`.status` (the
one answer every method gives) and :mod:`.settings` (the defaults they share).
"""
