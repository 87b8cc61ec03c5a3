#!/bin/bash
# NOSTOP=1 (no 2 s rule) gait and force on the 33 gaited jobs of seeds 110-139
cd /work/main
NOSTOP=1 bash docs/scripts/adaptation_s11/run2.sh out/s12/nostop110_gait.jsonl '{}' '{}' spray:110 rivella:121 spray:121 bottle2:122 bottle2:123 bottle1:124 bottle2:125 bottle2:126 rivella:128 spray:128 bottle1:131 spray:132 spray:134 bottle2:136 spray:137 spray:138 bottle1:111 rivella:113 bottle2:113 bottle2:115 spray:118 spray:120 bottle1:121 bottle1:122 spray:122 spray:123 spray:124 spray:125 spray:127 bottle2:129 spray:135 spray:136 bottle1:139
NOSTOP=1 COND=force bash docs/scripts/adaptation_s11/run2.sh out/s12/nostop110_force.jsonl '{}' '{}' spray:110 rivella:121 spray:121 bottle2:122 bottle2:123 bottle1:124 bottle2:125 bottle2:126 rivella:128 spray:128 bottle1:131 spray:132 spray:134 bottle2:136 spray:137 spray:138 bottle1:111 rivella:113 bottle2:113 bottle2:115 spray:118 spray:120 bottle1:121 bottle1:122 spray:122 spray:123 spray:124 spray:125 spray:127 bottle2:129 spray:135 spray:136 bottle1:139
echo done > out/s12/nostop110.done
