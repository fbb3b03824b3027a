#!/bin/bash
# One shard of a robustness study per task of a Slurm job array; `study merge` then writes exactly
# the unsharded outputs. Submit from the repository (a folder the nodes share), with `study` on the
# nodes' PATH (cargo install --path crates/study --locked), then the merge once every task is done:
#
#   JOBID=$(sbatch --parsable scripts/slurm-shards.sbatch studies/launch-robustness.toml 1000000 shards)
#   sbatch --dependency=afterok:$JOBID --wrap 'study merge shards/* --out reports/launch-robustness'
#
# Arguments, all optional: study file [studies/launch-robustness.toml], sample count [1000000],
# shard folder [shards]; task K writes <shard folder>/K. The shard count is the array's task count:
# --array=0-3 on the sbatch command line makes 4 shards (indices 0 to N-1; anything else is
# refused). A requeued task (scontrol requeue JOBID_K) continues its shard from the journal.
#SBATCH --job-name=study-shards
#SBATCH --array=0-7
#SBATCH --cpus-per-task=2
#SBATCH --requeue
set -euo pipefail
study_file=${1:-studies/launch-robustness.toml}
samples=${2:-1000000}
shards=${3:-shards}
: "${SLURM_ARRAY_TASK_ID:?not a job array task: submit with sbatch (--array=0-N-1)}"
count=$SLURM_ARRAY_TASK_COUNT
if [ "$SLURM_ARRAY_TASK_MIN" != 0 ] || [ "$SLURM_ARRAY_TASK_MAX" != $((count - 1)) ]; then
    echo "error: the array's task indices must be 0 to N-1 (step 1), not" \
        "$SLURM_ARRAY_TASK_MIN-$SLURM_ARRAY_TASK_MAX with $count tasks" >&2
    exit 2
fi
exec study run "$study_file" --samples "$samples" --threads "${SLURM_CPUS_PER_TASK:-1}" \
    --shard "$SLURM_ARRAY_TASK_ID/$count" --out "$shards/$SLURM_ARRAY_TASK_ID" --resume --quiet
