# Seeds kept elsewhere in the repository, read in place by run.sh and campaign.sh (sourced).
seeds_of() {
  case $1 in
    rplw) echo ../../core/policies ;;
    checkpoint) echo ../../docs/shielded/runs/shield-environment-300 ../../docs/ablations/kl-cap/kl-cap-0.02-600-s0 ;;
    mcap_replay) echo ../../tests/fixtures ;;
  esac
}
