"""The progress reporter: values of rate and ETA, how often it writes, known and unknown totals."""

from flynn.jobrun.progress import Progress


class Clock:
    """A clock the test moves by hand."""

    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def reporter(**kwargs):
    clock, lines = Clock(), []
    progress = Progress(lines.append, "train flynn iter 1", clock=clock, **kwargs)
    return progress, clock, lines


def test_rate_and_eta_from_the_average_since_the_start():
    progress, clock, lines = reporter(total=160)
    clock.now += 30
    progress.update(40, "loss 0.1234")
    assert lines == [
        "train flynn iter 1: 40/160 steps (25%), 1.33 steps/s, 30 s elapsed, ETA 1 min 30 s; "
        "loss 0.1234"
    ]
    slow, clock, lines = reporter(total=8)
    clock.now += 7200  # 2 steps in 2 h: the other 6 take 6 h at that rate
    slow.update(2)
    assert lines == [
        "train flynn iter 1: 2/8 steps (25%), 0.000278 steps/s, 2 h 00 min elapsed, ETA 6 h 00 min"
    ]


def test_at_most_one_line_per_interval_plus_the_last():
    progress, clock, lines = reporter(total=800, every=10.0)
    for done in range(1, 801):  # 800 updates over 50 s (1/16 s is exact in binary)
        clock.now += 0.0625
        progress.update(done)
    # t = 10, 20, 30, 40 s and the update that reaches the total (t = 50 s).
    assert len(lines) == 5
    assert lines[0] == (
        "train flynn iter 1: 160/800 steps (20%), 16 steps/s, 10 s elapsed, ETA 40 s"
    )
    assert lines[-1] == (
        "train flynn iter 1: 800/800 steps (100%), 16 steps/s, 50 s elapsed, ETA 0 s"
    )
    progress.update(800)  # reaching the total again writes nothing new
    progress.finish()
    assert len(lines) == 5
    assert not any("\r" in line or "\n" in line for line in lines)


def test_unknown_total_has_no_eta_and_finish_writes_the_closing_line():
    progress, clock, lines = reporter(unit="episodes", every=5.0)
    clock.now += 4
    progress.update(3)
    assert lines == []
    clock.now += 1
    progress.update(5)
    assert lines == ["train flynn iter 1: 5 episodes, 1 episodes/s, 5 s elapsed"]
    clock.now += 3
    progress.update(6)
    progress.finish("6 layouts")
    assert lines[-1] == "train flynn iter 1: 6 episodes, 0.75 episodes/s, 8 s elapsed; 6 layouts"
    progress.finish()  # nothing new since the last line
    assert len(lines) == 2


def test_an_upper_bound_total_says_so_and_tightens():
    progress, clock, lines = reporter(total=4800, upper_bound=True, every=1.0)
    clock.now += 4
    progress.update(1200, "2/8 episodes done")
    assert lines == [
        "train flynn iter 1: 1200/<=4800 steps, 300 steps/s, 4 s elapsed, ETA <=12 s; "
        "2/8 episodes done"
    ]
    clock.now += 0.25
    progress.total = 1500  # the other episodes all ended early: the bound is the count
    progress.update(1500)
    assert lines[-1] == "train flynn iter 1: 1500/<=1500 steps, 353 steps/s, 4 s elapsed, ETA 0 s"


def test_no_time_elapsed_gives_no_rate():
    progress, _, lines = reporter(total=10)
    progress.update(10)  # reached at once
    assert lines == ["train flynn iter 1: 10/10 steps (100%), ? steps/s, 0 s elapsed, ETA 0 s"]
    half, _, half_lines = reporter(total=10, every=0.0)
    half.update(5)
    assert half_lines == ["train flynn iter 1: 5/10 steps (50%), ? steps/s, 0 s elapsed, ETA ?"]
