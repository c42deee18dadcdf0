# Evaluation: every model's last checkpoint on the fixed episodes of each condition, then
# Table 1 and the performance and trajectory figures (paper "Results", Table I, Figs. 3-7).


rule evaluate_policy:
    input:
        checkpoint=final_checkpoint,
        wiring=wiring_files,
        weights=backbone_weights,
    output:
        episodes=flynn.layout.evaluation_shard(
            RESULTS, "{model}", "{training_seed}", "{condition}", "{shard}", ".parquet"
        ),
        trajectories=flynn.layout.evaluation_shard(
            RESULTS,
            "{model}",
            "{training_seed}",
            "{condition}",
            "{shard}",
            ".trajectories.parquet",
        ),
        states=flynn.layout.evaluation_shard(
            RESULTS,
            "{model}",
            "{training_seed}",
            "{condition}",
            "{shard}",
            ".states.npy",
        ),
    log:
        log_path("evaluate_policy", RUN, "{condition}", "shard{shard}"),
    benchmark:
        benchmark_path("evaluate_policy", RUN, "{condition}", "shard{shard}")
    priority: model_chain_priority
    conda:
        ENV
    resources:
        mem_mb=4000,
        gpu=evaluation_gpus,
    params:
        config=evaluation_job_config,
        state_stride=condition_state_stride,
    script:
        "../scripts/evaluate_policy.py"


rule merge_evaluation:
    input:
        episodes=evaluation_shards(".parquet"),
        trajectories=evaluation_shards(".trajectories.parquet"),
    output:
        episodes=flynn.layout.merged_evaluation(
            RESULTS, "{model}", "{training_seed}", "{condition}", ""
        ),
        trajectories=flynn.layout.merged_evaluation(
            RESULTS, "{model}", "{training_seed}", "{condition}", ".trajectories"
        ),
    log:
        log_path("merge_evaluation", RUN, "{condition}"),
    benchmark:
        benchmark_path("merge_evaluation", RUN, "{condition}")
    conda:
        ENV
    params:
        config=job_config(),
    script:
        "../scripts/merge_evaluation.py"


# The evaluation jobs' MLflow runs, written by one job from their episodes and sidecars
# (flynn.tracking.log_finished_jobs): an evaluation job imports no MLflow, and the store has
# one writer for them. Its table lists every evaluation job's metrics.
rule track_evaluations:
    input:
        planned(PLAN.evaluation_job_files),
    output:
        flynn.layout.table(RESULTS, "tracking/evaluations.csv"),
    log:
        log_path("track_evaluations"),
    benchmark:
        benchmark_path("track_evaluations")
    conda:
        ENV
    resources:
        **TRACKING_RESOURCES,
    params:
        config=job_config(),
    script:
        "../scripts/track_evaluations.py"


rule make_table1:
    input:
        planned(PLAN.merged_evaluations, ""),
    output:
        tex=report(
            flynn.layout.table(RESULTS, "table1.tex"),
            caption="../report/table1.rst",
            category="Table 1",
        ),
        csv=report(
            flynn.layout.table(RESULTS, "table1.csv"),
            caption="../report/table1_csv.rst",
            category="Table 1",
        ),
        seeds_csv=report(
            flynn.layout.table(RESULTS, "table1_seeds.csv"),
            caption="../report/table1_seeds.rst",
            category="Table 1",
        ),
    log:
        log_path("make_table1"),
    benchmark:
        benchmark_path("make_table1")
    conda:
        ENV
    params:
        config=job_config(
            "seed",
            "connectome.source",
            "models.vision.pretrained",
            *flynn.jobs.EVALUATION_PROTOCOL,
            # The caption names what each family trained on.
            *flynn.jobs.TRAINING_BUDGET,
        ),
        protocol_deviations=PROTOCOL_DEVIATIONS,
    script:
        "../scripts/make_table1.py"


# The CNNs trained without camera dropout beside the same CNNs with it and FLYNN (the paper's
# statement that they then fail with one eye or none): in a run that trains a variant.
rule make_controls:
    input:
        planned(PLAN.variant_comparison_inputs),
    output:
        csv=report(
            flynn.layout.table(RESULTS, "controls.csv"),
            caption="../report/controls.rst",
            category="Table 1",
        ),
        tex=flynn.layout.table(RESULTS, "controls.tex"),
    log:
        log_path("make_controls"),
    benchmark:
        benchmark_path("make_controls")
    conda:
        ENV
    params:
        config=job_config(
            "connectome.source", "evaluation.confidence", "evaluation.significance"
        ),
    script:
        "../scripts/make_controls.py"


# Every cell of the paper's Table I beside this run's value and interval, and a verdict on each
# of its claims (docs/evaluation.md).
rule compare_with_paper:
    input:
        table1=flynn.layout.table(RESULTS, "table1.csv"),
        pca=[
            flynn.layout.pca_file(RESULTS, model, FIRST_SEED, "json")
            for model in PLAN.paper_state_models()
        ],
        controls=PLAN.variant_targets()[:1],
    output:
        cells=report(
            flynn.layout.table(RESULTS, "paper_comparison.csv"),
            caption="../report/paper_comparison.rst",
            category="Against the paper",
        ),
        claims=report(
            flynn.layout.table(RESULTS, "paper_claims.csv"),
            caption="../report/paper_claims.rst",
            category="Against the paper",
        ),
    log:
        log_path("compare_with_paper"),
    benchmark:
        benchmark_path("compare_with_paper")
    conda:
        ENV
    params:
        config=job_config(),
        paper=PAPER_TABLE_ROWS,
    script:
        "../scripts/compare_with_paper.py"


rule plot_performance:
    input:
        flynn.layout.table(RESULTS, "table1.csv"),
    output:
        report(
            figure_pair("performance"),
            caption="../report/performance.rst",
            category="Figures",
            subcategory="Fig. 6 performance",
        ),
    log:
        log_path("plot_performance"),
    benchmark:
        benchmark_path("plot_performance")
    conda:
        ENV
    params:
        config=job_config("connectome.source"),
    script:
        "../scripts/plot_performance.py"


# The trajectory figures show the first training run of each model (the same episodes).
rule plot_trajectories:
    input:
        episodes=planned(PLAN.merged_evaluations, "", first_run_only=True),
        trajectories=planned(
            PLAN.merged_evaluations, ".trajectories", first_run_only=True
        ),
    output:
        flynn=report(
            figure_pair("trajectories_flynn"),
            caption="../report/trajectories_flynn.rst",
            category="Figures",
            subcategory="Fig. 4 FLYNN trajectories",
        ),
        realistic=report(
            figure_pair("trajectories_realistic"),
            caption="../report/trajectories_realistic.rst",
            category="Figures",
            subcategory="Fig. 5 realistic arena",
        ),
        vision_loss=report(
            figure_pair("trajectories_vision_loss"),
            caption="../report/trajectories_vision_loss.rst",
            category="Figures",
            subcategory="Fig. 7 vision loss",
        ),
    log:
        log_path("plot_trajectories"),
    benchmark:
        benchmark_path("plot_trajectories")
    conda:
        ENV
    params:
        config=job_config("seed", "connectome.source", *flynn.jobs.EVALUATION_PROTOCOL),
    script:
        "../scripts/plot_trajectories.py"


rule plot_arena:
    output:
        report(
            figure_pair("arena"),
            caption="../report/arena.rst",
            category="Figures",
            subcategory="Fig. 3 arena",
        ),
    log:
        log_path("plot_arena"),
    benchmark:
        benchmark_path("plot_arena")
    conda:
        ENV
    params:
        config=job_config("connectome.source"),
        layout_seed=1,
    script:
        "../scripts/plot_arena.py"


# Over training runs (rliable's metrics): IQM and P(model > FLYNN), with their numbers.
rule plot_aggregate:
    input:
        planned(PLAN.merged_evaluations, ""),
    output:
        pdf=report(
            flynn.layout.figure(RESULTS, "aggregate.pdf"),
            caption="../report/aggregate.rst",
            category="Figures",
            subcategory="Over training runs",
        ),
        png=flynn.layout.figure(RESULTS, "aggregate.png"),
        csv=flynn.layout.table(RESULTS, "aggregate.csv"),
    log:
        log_path("plot_aggregate"),
    benchmark:
        benchmark_path("plot_aggregate")
    conda:
        ENV
    params:
        config=job_config("seed", "connectome.source", *flynn.jobs.EVALUATION_PROTOCOL),
    script:
        "../scripts/plot_aggregate.py"


# The report's example episodes (flynn.analysis.film): per model and condition of the first
# training run, its lowest-seed success and lowest-seed failure, driven again and filmed.
rule film_examples:
    input:
        episodes=merged_evaluation(""),
        trajectories=merged_evaluation(".trajectories"),
        checkpoint=final_checkpoint,
        wiring=wiring_files,
        weights=backbone_weights,
    output:
        report(
            flynn.layout.film(RESULTS, "{model}", "{training_seed}", "{condition}"),
            caption="../report/episodes.rst",
            category="Example episodes",
            subcategory="{model}",
            labels={"model": "{model}", "condition": "{condition}"},
        ),
    log:
        log_path("film_examples", RUN, "{condition}"),
    benchmark:
        benchmark_path("film_examples", RUN, "{condition}")
    conda:
        ENV
    resources:
        mem_mb=4000,
    params:
        config=evaluation_job_config,
        state_stride=condition_state_stride,
        iteration=FINAL_ITERATION,
    script:
        "../scripts/film_examples.py"
