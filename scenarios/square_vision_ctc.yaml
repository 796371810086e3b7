# square.yaml under the name the paper's grid uses (scenarios/paper_tables.yaml).
base: square.yaml
name: square_vision_ctc
