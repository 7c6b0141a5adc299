"""The loop's in-step overlap: the source's calls run in order, each handed to the env's next
step, and one the step did not run still runs when its result is asked for."""

from controller.loop import _WhileDrawing


class _Env:
    def __init__(self, runs: bool):
        self.runs, self.handed = runs, []

    def run_while_drawing(self, fn):
        self.handed.append(fn)

    def step(self):
        fn, self.handed = (self.handed[-1] if self.handed else None), []
        if self.runs and fn is not None:
            fn()


def test_calls_run_in_order_in_the_steps_they_are_handed_to():
    env, order = _Env(runs=True), []
    w = _WhileDrawing(env)
    jobs = [w.submit(order.append, k) for k in range(3)]
    assert jobs[0].result() is None and order == [0]  # asked for before any step: run now
    for _ in range(2):
        w.before_step()
        env.step()
    assert order == [0, 1, 2] and all(j.done for j in jobs)


def test_a_call_a_step_did_not_run_runs_when_asked_for():
    env, order = _Env(runs=False), []
    w = _WhileDrawing(env)
    a, b = w.submit(order.append, "a"), w.submit(order.append, "b")
    w.before_step()  # hands "a" over; this env's step drops it
    env.step()
    assert order == [] and b.result() is None and order == ["a", "b"] and a.done


def test_an_error_is_raised_where_the_result_is_asked_for():
    def broken():
        raise RuntimeError("no frame")

    env = _Env(runs=True)
    w = _WhileDrawing(env)
    job = w.submit(broken)
    w.before_step()
    env.step()  # the env's step is not where it surfaces
    try:
        job.result()
    except RuntimeError as e:
        assert str(e) == "no frame"
    else:
        raise AssertionError("the error was lost")
    w.shutdown()
    assert env.handed == [None]
