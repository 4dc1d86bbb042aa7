# Workflow profile used automatically by `snakemake` in this directory.
cores: 2
printshellcmds: true
show-failed-logs: true
rerun-incomplete: true
keep-going: false
