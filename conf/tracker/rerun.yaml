# One .rrd recording per scene in <job>/recordings/; replay with `rerun <file>.rrd`.
kind: rerun
log_every: 10
app_id: recon
