name: no_depth
group: paper
depth: false
