"""What the jobs share (gripopt/jobs/_base.py): the docstrings of their shared parameters."""

import inspect
import subprocess
import sys

import pytest

import gripopt
from gripopt.jobs._base import SHARED_PARAMETERS, shared_parameters


def test_every_shared_parameter_line_of_a_job_docstring_is_filled_in():
    for name in gripopt.__all__:
        job = getattr(gripopt, name)
        if inspect.isfunction(job) and job.__doc__:
            marks = [line.strip() for line in job.__doc__.splitlines()]
            assert not [m for m in marks if m[1:-1] in SHARED_PARAMETERS], name


def test_a_docstring_naming_an_unknown_shared_parameter_fails_with_its_name():
    def job():
        """Parameters
        ----------
        {nonsense}
        """

    with pytest.raises(KeyError, match="nonsense"):
        shared_parameters(job)


def test_the_jobs_import_without_docstrings():
    # python -OO strips every docstring: the templating must leave the jobs importable
    code = "import gripopt.jobs.sweep, gripopt.jobs.evaluate, gripopt.jobs.compare"
    result = subprocess.run([sys.executable, "-OO", "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
