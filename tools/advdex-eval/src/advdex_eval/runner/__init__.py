"""The trial runner behind ``advdex-eval trials`` and ``advdex-eval merge`` (docs/advdex-eval.md).

Modules, one job each::

    plan       select_tasks, build_plan (the first N of each task's protocol), parse_shard, shard
    registry   POLICIES, register_policy, resolve_policy (--policy value -> PolicySpec), build_policy
    policies   RandomPolicy, ReplayPolicy, checkpoint_policy (the built-in policies)
    execute    run_trial(env, policy, trial, replan=...) -> record; error_record; trial_seed
    local      EnvCache, run_one(envs, policy, trial, config, camera, watcher) -> record, build_watcher,
               run_local(trials, config) -> records in this process (what a worker does, without the processes)
    workers    WorkerConfig, run_pool(trials, config, workers, timeout_s) -> records as they finish
    results    wilson, summarize, rich_table, markdown_table, ResultsDir (atomic), read_results, merge
    video      write_video(frames, stem, fps) -> .mp4 (or .gif without an encoder)
    run        evaluate(trials, run, tasks, config, out, ...) -> Outcome(summary, path, interrupted)

Ctrl-C and SIGTERM interrupt a run through ``advdex_common.signals.interrupt_on_signals`` (``evaluate`` and
``demos`` alike): the finished trials are kept.

Nothing heavy is imported here: the parent process never needs torch or a GL context.
"""
