name: no_depth_prior
group: extra
depth_prior: false
