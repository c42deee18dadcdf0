$schema: "https://json-schema.org/draft/2020-12/schema"
title: flynn pipeline configuration
description: >-
  Every key of config.yaml, config/tiny.yaml and config/paper.yaml. Unknown keys are rejected;
  missing keys take the default given here.
type: object
additionalProperties: false
properties:
  preset:
    type: string
    enum: [default, tiny, paper, paper-size, seeds, spread, nulls, controls]
    default: default
    description: Name of the preset this run follows; recorded in provenance and table captions.
  run:
    type: string
    pattern: "^([a-z0-9][a-z0-9_-]*)?$"
    default: ""
    description: >-
      Name of this run: "" is the default run, under results/; a named run writes under
      results/runs/<run>/ only, so that a control or an overlay never overwrites the default's
      files, and reads the default run's files where its job would write the same
      (flynn.variants: the whole lineage made by the same job configuration and code).
      Recorded beside the preset in every table and figure.
  seed:
    type: integer
    minimum: 0
    default: 0
    description: Base seed; every random stream of the run is derived from it (flynn.seeding).
  device:
    type: string
    enum: [auto, cpu, cuda]
    default: auto
    description: >-
      Torch device of training, collection and evaluation jobs: auto = CUDA when torch sees a
      GPU, else CPU; cuda fails when none is visible. Rendering uses MuJoCo's EGL backend.
  reproducibility:
    type: string
    enum: [portable, native]
    default: portable
    description: >-
      portable = every job pins the CPU kernels of torch, oneDNN, MKL, OpenBLAS, NumPy and
      llvmpipe to what every x86-64-v3 CPU (AVX2 + FMA) has and computes on one thread with
      torch's deterministic algorithms, so that any x86-64-v3 machine gives the same bytes
      (docs/reproducibility.md);
      native = each library uses the best the CPU has and the job's threads (faster; the
      numbers are that CPU's own). Part of every job's configuration: switching reruns all.
  connectome:
    type: object
    additionalProperties: false
    default: {}
    description: Where the connectome comes from and how it is turned into a weight matrix.
    properties:
      source:
        type: string
        enum: [synthetic, flywire]
        default: synthetic
        description: >-
          synthetic = generated FAFB-format files (offline); flywire = download the FlyWire
          FAFB v783 Codex files.
      min_synapses:
        type: integer
        minimum: 1
        default: 5
        description: Keep a (pre, post) pair when its synapse total over all neuropils is at least this.
      spectral_radius:
        type: number
        exclusiveMinimum: 0
        default: 0.9
        description: Synapse counts are scaled so that the weight matrix has this spectral radius.
      synthetic:
        type: object
        additionalProperties: false
        default: {}
        description: Size and density of the synthetic FAFB-format connectome.
        properties:
          n_neurons:
            type: integer
            minimum: 500
            maximum: 1000000
            default: 4000
            description: Number of neurons (139255 reproduces the FlyWire v783 size).
          mean_out_degree:
            type: number
            exclusiveMinimum: 0
            default: 24.0
            description: Target connections per neuron (38.4 at FlyWire v783 density).
          eye_columns:
            type: [array, "null"]
            items: {type: integer, minimum: 7}
            minItems: 2
            maxItems: 2
            default: null
            description: >-
              Columns of the left and right eye, each holding one L1, L2 and L3 (null = v783's
              800 per eye scaled to n_neurons; [736, 770] gives the authors' 2,208 / 2,310 L
              neurons).
          jo_neurons:
            type: [integer, "null"]
            minimum: 2
            default: null
            description: >-
              Johnston's-organ wind/gravity neurons (null = v783's 484 scaled; 222 = the
              authors' JO-C and JO-E list).
          anterior_bristles:
            type: [array, "null"]
            items: {type: integer, minimum: 1}
            minItems: 2
            maxItems: 2
            default: null
            description: >-
              Anterior head-bristle neurons of the left and right side (null = the authors'
              share, 77 of v783's ~305 head bristles, scaled; [37, 40] = their lists).
      flywire:
        type: object
        additionalProperties: false
        default: {}
        description: FlyWire Codex static-file download.
        properties:
          base_url:
            type: string
            pattern: "^(https?|file)://.+/$"
            default: https://storage.googleapis.com/flywire-data/codex/data/fafb/783/
            description: URL of the folder holding the Codex v783 files (must end with '/').
          connections_file:
            type: string
            enum: [connections.csv.gz, connections_princeton.csv.gz]
            default: connections.csv.gz
            description: >-
              Which Codex edge list to use; connections_princeton.csv.gz is the variant the
              authors used.
          sha256:
            type: object
            default: {}
            additionalProperties:
              type: string
              pattern: "^[0-9a-f]{64}$"
            description: >-
              Extra or overriding sha256 pins per file name; files with no pin here or in
              flynn.connectome.flywire have the hash of their first download recorded and
              enforced from then on.
          allow_count_mismatch:
            type: boolean
            default: false
            description: >-
              Go on when the prepared FlyWire wiring's connection count differs from the
              paper's 5,342,445 by more than 1 % (prepare_connectome stops otherwise); every
              difference is in stats.json either way.
          retries:
            type: integer
            minimum: 0
            default: 5
            description: Retries after an interrupted or failed transfer (resumed with HTTP Range).
          timeout_s:
            type: number
            exclusiveMinimum: 0
            default: 60
            description: Socket timeout of each request, in seconds.
      graph_metrics:
        type: object
        additionalProperties: false
        default: {}
        description: Sampling behind the clustering and path-length figures in stats.json.
        properties:
          clustering_nodes:
            type: integer
            minimum: 10
            default: 2000
            description: Nodes whose local clustering coefficient is averaged.
          path_sources:
            type: integer
            minimum: 1
            default: 32
            description: BFS sources for the mean shortest path (to all reachable nodes).
      smallworld:
        type: object
        additionalProperties: false
        default: {}
        description: The Watts-Strogatz control wiring (SmallWorldNet).
        properties:
          rewire_p:
            type: number
            minimum: 0
            maximum: 1
            default: 0.1
            description: Watts-Strogatz rewiring probability of each lattice edge.
          louvain_resolution:
            type: number
            exclusiveMinimum: 0
            default: 1.0
            description: >-
              Resolution of the Louvain communities the sensory populations are drawn from
              (1.0, python-louvain's default, as the authors ran it; lower gives fewer, larger
              communities).
          restarts:
            type: integer
            minimum: 1
            default: 200
            description: Random restarts of the community-assignment search (local search).
      rewired:
        type: object
        additionalProperties: false
        default: {}
        description: >-
          The degree-preserving rewired fly wiring (model rewired, a control beyond the paper):
          the fly's graph after directed double-edge swaps, every neuron's degrees kept.
        properties:
          swaps_per_edge:
            type: number
            exclusiveMinimum: 0
            default: 10
            description: >-
              Proposed swaps per connection (10 x E by default; stats.json reports how many
              were accepted).
      nulls:
        type: array
        default: []
        description: >-
          Null wirings beyond the paper (docs/nulls.md): families of controls, each drawn several
          times. Draw k of a family is the wiring results/connectome/<family>/draw<k>/ and the
          model <family>-draw<k>, trained and evaluated exactly as FLYNN; results/nulls.csv
          sets FLYNN against each family's draws. Empty (the default): no draw is built and
          Table 1 is unchanged either way (config/nulls.yaml draws five of each).
        items:
          type: object
          additionalProperties: false
          required: [family, draws]
          properties:
            family:
              type: string
              enum: [rewired, weight_shuffle, smallworld]
              description: >-
                rewired: the fly's graph after degree-preserving swaps (connectome.rewired);
                weight_shuffle: the fly's graph with its synapse counts permuted among its
                connections; smallworld: SmallWorldNet's Watts-Strogatz wiring
                (connectome.smallworld).
            draws:
              type: integer
              minimum: 1
              maximum: 1000
              description: >-
                Draws 1..draws; adding one builds, trains and evaluates only the new draw.
            seed:
              type: integer
              minimum: 0
              default: 0
              description: >-
                The family's graph seed: draw k's wiring draws the stream (seed, family, k),
                independent of every other draw and of the single control models.
            training_seeds:
              type: array
              items: {type: integer, minimum: 0}
              minItems: 1
              uniqueItems: true
              default: [0]
              description: >-
                FLYNN's training runs each draw is trained as (each must be in
                dagger.training_seeds): a draw's run k is compared with FLYNN's run k.
      ports:
        type: object
        additionalProperties: false
        default: {}
        description: Which labelled neurons form the sensory and motor port populations.
        properties:
          eye_types:
            type: array
            items: {type: string}
            minItems: 1
            uniqueItems: true
            default: [L1, L2, L3]
            description: column_assignment types fed by the cameras (one population per type and eye).
          jo_sub_class:
            type: string
            default: wind_gravity
            description: classification sub_class of the Johnston's-organ wind neurons.
          jo_type_prefixes:
            type: array
            items: {type: string}
            uniqueItems: true
            default: [JO-C, JO-E]
            description: >-
              Keep JO neurons whose primary_type starts with one of these; empty = the whole
              sub_class.
          jo_include_untyped:
            type: boolean
            default: false
            description: >-
              Also keep the sub_class's neurons without a primary_type (the authors' list is
              JO-C and JO-E neurons only, 222).
          bristle_sub_class:
            type: string
            default: head bristle
            description: classification sub_class of the head-bristle (touch) neurons.
          bristle_types:
            type: array
            items: {type: string}
            uniqueItems: true
            default: [BM_Ant, BM_Fr, BM_FrOr, BM_Or, BM_Vib]
            description: >-
              Keep head-bristle neurons whose primary_type is one of these (or one of these
              followed by '_'): the bristle mechanosensory types of the anterior head (antenna,
              frons, fronto-orbital, orbital, vibrissae; Eichler et al. 2024, Fig. 1A). Empty =
              the whole sub_class.
          descending_super_class:
            type: string
            default: descending
            description: classification super_class of the descending (motor-command) neurons.
  models:
    type: object
    additionalProperties: false
    default: {}
    description: Architecture constants of the policies.
    properties:
      wired:
        type: object
        additionalProperties: false
        default: {}
        description: >-
          FLYNN, SmallWorldNet and the rewired fly (the connectome RNN on the fly, small-world
          or rewired wiring).
        properties:
          alpha_init:
            type: number
            exclusiveMinimum: 0
            exclusiveMaximum: 1
            default: 0.792
            description: >-
              Initial retention alpha of every leak class in h' = alpha h + (1 - alpha)
              tanh(...); the authors' update rate 0.208 is 1 - alpha.
          alpha_min:
            type: number
            minimum: 0
            exclusiveMaximum: 1
            default: 0.0
            description: >-
              Lower bound of alpha (alpha = min + (max - min) * sigmoid(logit)); 0 with
              alpha_max 0.99 is the authors' parameterisation (update rate 0.01 + 0.99
              sigmoid).
          alpha_max:
            type: number
            exclusiveMinimum: 0
            maximum: 1
            default: 0.99
            description: Upper bound of alpha.
          wind_hidden:
            type: integer
            minimum: 1
            default: 128
            description: Hidden width of the wind MLP 2 -> hidden -> n_JO.
          readout_hidden:
            type: array
            items: {type: integer, minimum: 1}
            minItems: 2
            maxItems: 2
            default: [128, 64]
            description: Hidden widths of the readout MLP n_DN -> h1 -> h2 -> 2.
          checkpoint_segment:
            type: integer
            minimum: 1
            default: 10
            description: Steps per recomputed segment when training on chunks (memory vs time).
          neuron_order:
            type: string
            enum: [file, rcm]
            default: file
            description: >-
              Order of the neurons inside the model (file = the wiring's; rcm = reverse
              Cuthill-McKee of the symmetrised wiring, for locality in the sparse product).
              Outputs, hidden states and gradients are the same up to float reassociation.
      vision:
        type: object
        additionalProperties: false
        default: {}
        description: EfficientNet-B0 / MobileNetV3-large + GRU baselines.
        properties:
          image_side:
            type: integer
            minimum: 8
            default: 30
            description: Each eye is resized to image_side x image_side (area interpolation).
          gru_hidden:
            type: integer
            minimum: 1
            default: 256
            description: GRU hidden size.
          head_hidden:
            type: integer
            minimum: 1
            default: 128
            description: Hidden width of the MLP after the GRU.
          pretrained:
            type: string
            enum: [random, imagenet]
            default: random
            description: >-
              Backbone initialisation: random, or torchvision's ImageNet weights (the
              authors'; downloaded by rule download_imagenet_weights, checked by sha256; the
              1-channel stem is re-initialised either way).
          imagenet_base_url:
            type: string
            pattern: "^(https?|file)://.+/$"
            default: https://download.pytorch.org/models/
            description: >-
              Folder URL of torchvision's weight files (must end with '/'); offline, a
              file:///folder/ holding a copy.
  dagger:
    type: object
    additionalProperties: false
    default: {}
    description: DAgger training of every model (paper section "Model Training").
    properties:
      models:
        type: array
        items: {type: string, enum: [flynn, smallworld, rewired, efficientnet, mobilenet, efficientnet-nodrop, mobilenet-nodrop]}
        minItems: 1
        uniqueItems: true
        default: [flynn, smallworld, rewired, efficientnet, mobilenet]
        description: Models trained (and later evaluated) by this run.
      training_seeds:
        type: array
        items: {type: integer, minimum: 0}
        minItems: 1
        uniqueItems: true
        default: [0]
        description: >-
          Independent training runs of every model (results/models/<model>/seed<k>/): each has
          its own DAgger layouts, noise, sampling and initial weights; all are evaluated on the
          same episodes. Seed 0 is the single run of earlier versions, number for number. With
          several, Table 1 gives means over the runs (config/seeds.yaml).
      model_training_seeds:
        type: object
        default: {}
        description: >-
          A model's own training runs, in place of dagger.training_seeds for it: each a subset
          of dagger.training_seeds that keeps its first run (the one the figures and films
          show), so that run k of every model still shares its layouts and seeds. Runs a costly
          model fewer times than FLYNN; Table 1 then counts each row's runs (a one-run row has
          no spread across runs), and the McNemar test pairs the runs both models have. An entry
          of a model the run does not train has no effect.
        propertyNames: {enum: [flynn, smallworld, rewired, efficientnet, mobilenet, efficientnet-nodrop, mobilenet-nodrop]}
        additionalProperties:
          type: array
          items: {type: integer, minimum: 0}
          minItems: 1
          uniqueItems: true
      iterations:
        type: integer
        minimum: 1
        maximum: 8
        default: 4
        description: DAgger iterations per model.
      beta:
        type: array
        items: {type: number, minimum: 0, maximum: 1}
        minItems: 1
        default: [1.0, 0.5, 0.0, 0.0]
        description: Teacher share of the executed command per iteration (last value repeats).
      noise:
        type: array
        items: {type: number, minimum: 0}
        minItems: 1
        default: [0.5, 0.3, 0.1, 0.0]
        description: >-
          Steering noise amplitude per iteration, as a fraction of the maximum wheel speed
          (last value repeats).
      noise_hold_steps:
        type: integer
        minimum: 1
        default: 50
        description: Each noise draw is held for this many steps...
      noise_period_steps:
        type: integer
        minimum: 1
        default: 60
        description: ...and a new one starts every this many steps.
      episodes_per_iteration:
        type: integer
        minimum: 1
        maximum: 100000
        default: 16
        description: New episodes collected per iteration (500 in the paper).
      shards:
        type: integer
        minimum: 1
        maximum: 10000
        default: 2
        description: Collection jobs per iteration (episodes are split evenly between them).
      train_steps:
        type: integer
        minimum: 1
        maximum: 1000000
        default: 40
        description: Optimiser steps per iteration (300 in the paper).
      batch_chunks:
        type: integer
        minimum: 1
        maximum: 4096
        default: 16
        description: Chunks per optimiser step (128 in the paper), split over accumulation.
      accumulation:
        type: integer
        minimum: 1
        default: 1
        description: Gradient-accumulation micro-batches per optimiser step (2 in the paper).
      buffer_capacity:
        type: integer
        minimum: 1
        maximum: 1000000
        default: 10000
        description: FIFO capacity of each behaviour category, in chunks.
      validation_episodes:
        type: integer
        minimum: 0
        maximum: 10000
        default: 8
        description: Held-out checker episodes run after each iteration (success rate logged).
      unequal_budgets:
        type: boolean
        default: false
        description: >-
          Let the model families train on different numbers of chunks per iteration
          (train_steps x batch_chunks); Table 1's caption then names each model's budget.
          false: such a difference is a configuration error, so that the table compares models
          trained alike.
      max_steps:
        type: integer
        minimum: 1
        maximum: 100000
        default: 600
        description: >-
          Episode limit of DAgger's collection and validation episodes (600 steps = 12 s, the
          authors' max_episode_steps); evaluation.max_steps is evaluation's own.
      wired:
        type: object
        additionalProperties: false
        default: {}
        description: Training constants of FLYNN, SmallWorldNet and the rewired fly.
        properties:
          train_steps:
            type: [integer, "null"]
            minimum: 1
            maximum: 1000000
            default: null
            description: This family's optimiser steps per iteration (null = dagger.train_steps).
          batch_chunks:
            type: [integer, "null"]
            minimum: 1
            maximum: 4096
            default: null
            description: This family's chunks per optimiser step (null = dagger.batch_chunks).
          burn_in:
            type: integer
            minimum: 0
            default: 50
            description: Steps run before the loss counts (the state warms up).
          unroll:
            type: integer
            minimum: 1
            default: 80
            description: Steps that count in the loss; a chunk is burn_in + unroll steps.
          stride:
            type: integer
            minimum: 1
            default: 50
            description: Steps between consecutive chunk starts in a segment.
          learning_rate:
            type: number
            exclusiveMinimum: 0
            default: 0.0003
            description: Adam learning rate (leak and retina rates get 0.1 x this).
          grad_clip:
            type: number
            exclusiveMinimum: 0
            default: 2.0
            description: Gradient-norm clip.
          ratios:
            type: object
            additionalProperties: false
            default: {}
            description: >-
              Share of each behaviour category in a batch (renormalised over the non-empty
              ones); the authors' FLYNN values.
            properties:
              straight: {type: number, minimum: 0, default: 0.2, description: straight driving}
              turn: {type: number, minimum: 0, default: 0.25, description: turning}
              collision: {type: number, minimum: 0, default: 0.2, description: around a collision}
              pre_collision: {type: number, minimum: 0, default: 0.25, description: just before a collision}
              start: {type: number, minimum: 0, default: 0.1, description: the first steps of an episode}
          camera_dropout:
            type: array
            items: {type: number, minimum: 0, maximum: 1}
            minItems: 3
            maxItems: 3
            default: [0.0, 0.0, 0.0]
            description: >-
              Per-chunk probability of (left eye off, right eye off, both off); the connectome
              models never see dropout, so anything but zeros is an error.
      vision:
        type: object
        additionalProperties: false
        default: {}
        description: Training constants of the EfficientNet and MobileNet baselines.
        properties:
          train_steps:
            type: [integer, "null"]
            minimum: 1
            maximum: 1000000
            default: null
            description: This family's optimiser steps per iteration (null = dagger.train_steps).
          batch_chunks:
            type: [integer, "null"]
            minimum: 1
            maximum: 4096
            default: null
            description: This family's chunks per optimiser step (null = dagger.batch_chunks).
          burn_in:
            type: integer
            minimum: 0
            default: 32
            description: Steps run before the loss counts (the state warms up).
          unroll:
            type: integer
            minimum: 1
            default: 40
            description: Steps that count in the loss; a chunk is burn_in + unroll steps.
          stride:
            type: integer
            minimum: 1
            default: 32
            description: Steps between consecutive chunk starts in a segment.
          learning_rate:
            type: number
            exclusiveMinimum: 0
            default: 0.0001
            description: Adam learning rate (leak and retina rates get 0.1 x this).
          grad_clip:
            type: number
            exclusiveMinimum: 0
            default: 1.0
            description: Gradient-norm clip.
          ratios:
            type: object
            additionalProperties: false
            default: {}
            description: >-
              Share of each behaviour category in a batch (renormalised over the non-empty
              ones); the authors' CNN values.
            properties:
              straight: {type: number, minimum: 0, default: 0.25, description: straight driving}
              turn: {type: number, minimum: 0, default: 0.25, description: turning}
              collision: {type: number, minimum: 0, default: 0.2, description: around a collision}
              pre_collision: {type: number, minimum: 0, default: 0.2, description: just before a collision}
              start: {type: number, minimum: 0, default: 0.1, description: the first steps of an episode}
          camera_dropout:
            type: array
            items: {type: number, minimum: 0, maximum: 1}
            minItems: 3
            maxItems: 3
            default: [0.2, 0.2, 0.2]
            description: >-
              Per-chunk probability of (left eye off, right eye off, both off); the connectome
              models never see dropout.
  evaluation:
    type: object
    additionalProperties: false
    default: {}
    description: The fixed evaluation episodes behind Table 1 and Figs. 4-7 (paper "Results").
    properties:
      episodes:
        type: integer
        minimum: 1
        maximum: 100000
        default: 300
        description: >-
          Episodes per model and condition; layout seeds 1..episodes, shared by every model and
          condition and disjoint from the DAgger seeds (>= 10^9).
      shards:
        type: integer
        minimum: 1
        maximum: 10000
        default: 1
        description: Jobs per (model, condition); the episodes are split evenly between them.
      conditions:
        type: array
        items: {type: string, enum: [checker, realistic, left_eye, right_eye, blind]}
        minItems: 1
        uniqueItems: true
        default: [checker, realistic, left_eye, right_eye, blind]
        description: >-
          Evaluation conditions: checker and realistic arenas with full vision; left eye
          only, right eye only and blind in the checker arena.
      film_conditions:
        type: object
        default: {}
        description: >-
          The conditions a model's example episodes are filmed in (rule film_examples), per
          model; a model not named here is filmed in every evaluated condition.
        propertyNames: {enum: [flynn, smallworld, rewired, efficientnet, mobilenet, efficientnet-nodrop, mobilenet-nodrop]}
        additionalProperties:
          type: array
          items: {type: string, enum: [checker, realistic, left_eye, right_eye, blind]}
          uniqueItems: true
      max_steps:
        type: integer
        minimum: 1
        maximum: 100000
        default: 600
        description: Episode limit (600 steps = 12 s); success = goal reached within it.
      collision_merge_steps:
        type: integer
        minimum: 1
        default: 10
        description: Contacts closer than this many steps apart count as one collision.
      bootstrap_samples:
        type: integer
        minimum: 100
        maximum: 1000000
        default: 2000
        description: Resamples of episodes for the bootstrap intervals of the means.
      confidence:
        type: number
        exclusiveMinimum: 0
        exclusiveMaximum: 1
        default: 0.95
        description: Level of the Wilson and bootstrap intervals.
      significance:
        type: number
        exclusiveMinimum: 0
        exclusiveMaximum: 1
        default: 0.05
        description: >-
          McNemar p-value below which a model's success differs from FLYNN's (marked in the
          table).
      dagger_near_zero_success:
        type: number
        minimum: 0
        maximum: 1
        default: 0.05
        description: >-
          Success rate at or below which a model's low collision counts are marked with a
          dagger instead of bolded (the paper's footnote).
      no_vision_use_below:
        type: number
        minimum: 0
        maximum: 1
        default: 0.05
        description: >-
          Vision use (table1.csv's vision_use: mean change of the command when both eyes are
          blanked, over the mean command) on the checkerboard below which Table 1's caption
          says that a model does not use vision.
      connectome_gpus:
        type: integer
        minimum: 0
        default: 0
        description: >-
          GPUs requested by each evaluate job of the connectome models (a resource for
          cluster executors; the CNN evaluations stay on CPUs).
      state_stride:
        type: integer
        minimum: 0
        default: 5
        description: >-
          Keep the hidden state (every neuron of a connectome RNN, the GRU state of a CNN)
          at every state_stride-th step for the PCA stage, as float16 (0 = keep none). At full
          size one kept step of FLYNN is 139,255 x 2 bytes.
      state_conditions:
        type: array
        items: {type: string, enum: [checker, realistic, left_eye, right_eye, blind]}
        uniqueItems: true
        default: [checker, left_eye, right_eye, blind]
        description: Conditions whose hidden states are kept (the PCA uses the four vision conditions).
  analysis:
    type: object
    additionalProperties: false
    default: {}
    description: Internal-state analysis (paper Fig. 8, PCA / KDE / BF = BL + BR).
    properties:
      models:
        type: array
        items: {type: string, enum: [flynn, smallworld, rewired, efficientnet, mobilenet, efficientnet-nodrop, mobilenet-nodrop]}
        uniqueItems: true
        default: [flynn, smallworld, rewired]
        description: >-
          Models whose hidden states are analysed (the paper: the two connectome models; the
          CNNs' GRU states work too).
      components:
        type: integer
        minimum: 2
        default: 10
        description: Principal components of the vector test (the paper uses 10).
      bootstrap_samples:
        type: integer
        minimum: 0
        maximum: 1000000
        default: 200
        description: Episode resamples for the intervals of |BF|, |BL+BR| and the cosine (0 = none).
      confidence:
        type: number
        exclusiveMinimum: 0
        exclusiveMaximum: 1
        default: 0.95
        description: Level of those intervals.
  tracking:
    type: object
    additionalProperties: false
    default: {}
    description: >-
      Experiment tracking with MLflow: every training and evaluation job logs one run (its
      configuration, losses, validation and per-condition metrics, tags). Never changes a
      result, and changing it reruns no job.
    properties:
      enabled:
        type: boolean
        default: true
        description: Log the training and evaluation jobs to MLflow.
      uri:
        type: [string, "null"]
        default: null
        description: >-
          MLflow tracking URI (a team's server, e.g. http://mlflow.example.org:5000); null =
          the embedded SQLite store sqlite:///results/mlflow.db, relative to the workflow folder.
