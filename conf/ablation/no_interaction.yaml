name: no_interaction
group: paper
interaction: false
