import subprocess
import sys


def test_lp_backend_writes_nothing_to_stdout():
    # highspy >= 1.16 prints a banner from its constructor, at the C level; the backend
    # must keep it off stdout (a sweep of hundreds of episodes would print it per worker).
    code = (
        "from gutopt.games import solve_zero_sum\n"
        "import threading\n"
        "solve_zero_sum([[1.0, -1.0], [-1.0, 1.0]], backend='highspy')\n"
        "t = threading.Thread(target=solve_zero_sum, args=([[2.0, 0.0], [0.0, 1.0]],))\n"
        "t.start(); t.join()\n"
        "print('done')\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout == "done\n"
    assert "HiGHS" not in out.stderr
