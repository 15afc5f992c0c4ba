# Optuna's tree-structured Parzen estimator through Study.ask/tell.
name: tpe
budget: 1530
constraints: penalty       # penalty | feasibility_first (Optuna's constraints_func on the violation)
batch_size: 30             # trials asked before they are evaluated together
startup_trials: 30         # random trials before TPE models the results
multivariate: true
constant_liar: true        # pending trials of a batch count as bad, so a batch spreads out
storage: null              # an RDB URL (sqlite:///study.db) shares one study between processes or jobs
study_name: null           # null: named after the settings digest
include_baseline: true     # the baseline is enqueued as the first trial
