# @package _global_
# agent=learned: the head the checkpoint or exported file holds drives (ckpt=PATH), whichever
# it is (a head of your own too), with the paper's protocol as for agent=rmp.
agent: learned
