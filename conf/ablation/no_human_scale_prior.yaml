name: no_human_scale_prior
group: extra
human_scale_prior: false
