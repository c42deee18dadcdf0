#!/usr/bin/env bash
# Compile the LaTeX the DAG writes (Table 1, the PCA summary) in a minimal document that
# \inputs them, as a paper would. Needs pdflatex with booktabs and multirow (CI installs
# texlive-latex-base/-recommended/-extra; the user's bootstrap does not).
#   bash scripts/check_latex.sh [results]
set -euo pipefail
results=$(cd "${1:-results}" && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
for file in table1.tex analysis/pca_summary.tex; do
  test -s "$results/$file" || { echo "check_latex: $results/$file missing or empty" >&2; exit 1; }
done
# The comparison with null wirings, where the run has one (connectome.nulls).
nulls=""
if test -e "$results/nulls.tex"; then nulls="\\input{$results/nulls.tex}"; fi
cat > "$work/main.tex" <<TEX
\documentclass{article}
\usepackage{booktabs}
\usepackage{multirow}
\begin{document}
\input{$results/table1.tex}
\input{$results/analysis/pca_summary.tex}
$nulls
% The PCA macros must be defined and print.
\pcaFLYNNBF{} \pcaFLYNNBLBR{} \pcaFLYNNCosine{} \pcaFLYNNVariance{}
\end{document}
TEX
# Twice, as a paper is built: the first pass writes the label of Table 1 to main.aux.
for pass in 1 2; do
  if ! (cd "$work" && pdflatex -interaction=nonstopmode -halt-on-error main.tex > build.log 2>&1); then
    tail -30 "$work/build.log" >&2
    echo "check_latex: pdflatex failed on table1.tex / pca_summary.tex (pass $pass)" >&2
    exit 1
  fi
done
if grep -E '^(LaTeX|Package) .*(Warning|Error)' "$work/main.log" | grep -v 'Font'; then
  echo "check_latex: LaTeX warnings above" >&2
  exit 1
fi
echo "check_latex: table1.tex and pca_summary.tex compile ($(grep -o '[0-9]* page' "$work/main.log" | head -1))"
