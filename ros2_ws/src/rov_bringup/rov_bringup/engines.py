"""Which engine a run takes: the headless twin where it can show the run, else the graph.

Above both the launcher (whose options a run's arguments are) and the twin
(:func:`rov_bringup.headless.problem` says what it cannot show), so that the command-line
helpers of :mod:`rov_bringup.cli`, which the launcher itself uses, import neither."""


def case_engine(engine: str, args) -> tuple:
    """The engine a run of the launcher arguments ``args`` takes when ``engine`` is asked ->
    (engine, None) or ('graph', why the twin cannot run it: rov_bringup.headless.problem)."""
    if engine != 'headless':
        return engine, None
    from rov_bringup import headless, launcher  # at call time: both are heavy to import

    try:
        ns = launcher.parser().parse_args(list(args))
    except SystemExit:  # not the launcher's options: the run itself says so, on either engine
        return engine, None
    reason = headless.problem(launcher.LaunchConfig(**vars(ns)))
    return ('graph', reason) if reason else ('headless', None)


def engine_batch(engine: str, batch, tag: str) -> list:
    """[(run id, launcher arguments)] -> [(run id, arguments, the engine it takes)] for
    rov_bringup.runs.execute, each on ``engine`` unless only the graph can show it
    (:func:`case_engine`), which a line ``[tag] id: on the graph (why)`` says."""
    out = []
    for rid, args in batch:
        eng, why = case_engine(engine, args)
        if why:
            print(f'[{tag}] {rid}: on the graph ({why})', flush=True)
        out.append((rid, list(args), eng))
    return out
