# @package _global_
# agent=controls: the learned controls head drives (ckpt=PATH) with the expert and rollout
# defaults, the paper's protocol: recovery none, expert=default where the head uses the expert.
agent: controls
