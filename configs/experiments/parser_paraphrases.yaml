# Table V's language side: the rules parser's exact-parse rate on the dev, held-out and issue-22 paraphrase sets (lovmm/eval/studies/data/paraphrases.json); ground truth: the hand-written expected subtasks; writes benchmarks/results/parser_paraphrases.json unless --out FILE.
study: parser_paraphrases    # lovmm.eval.studies.parser_paraphrases
title: "Parser on paraphrases"
args: [--parser, rules]
tiny_args: [--parser, rules]
