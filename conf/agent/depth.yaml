# @package _global_
# agent=depth: the learned depth head drives (ckpt=PATH) with the expert and rollout
# defaults, the paper's protocol: recovery none, expert=default where the head uses the expert.
agent: depth
