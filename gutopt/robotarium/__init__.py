"""GUT pursuit experiments on the Robotarium's real robots.

* :mod:`gutopt.robotarium.runner` -- the experiment loop on an rps ``Robotarium`` object;
* :mod:`gutopt.robotarium.entry` -- the rps glue that becomes the exported ``main.py``;
* :mod:`gutopt.robotarium.bundle` -- writes ``main.py`` and the modules it needs as flat,
  plain files generated from this package's source (numpy, scipy, rps and the standard
  library only);
* :mod:`gutopt.robotarium.cli` -- ``gutopt-robotarium export`` / ``run``.

Nothing is imported here, so that the bundle never needs this file.
"""
