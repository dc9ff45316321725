"""The command line: a thin click layer over :mod:`groupleader.pipeline` and :mod:`groupleader.evaluation`.

Errors from :mod:`groupleader.core.errors` become one line and an exit code (2 bad input or
usage, 1 a failure while processing, 130 Ctrl-C). Modules: ``main`` (the commands), ``vocab``
(one spelling per concept on the command line, and the old spellings kept for one version).
"""
