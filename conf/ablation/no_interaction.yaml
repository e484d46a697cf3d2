name: no_interaction
interaction: false
