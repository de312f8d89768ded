# A noise-free control task: the state components and the control against
# the iteration, one series per gain K (the paper's Figs. 4-6).
# CSV: gain,iteration,<states>,<controls>,<outputs>_des,relative_error.
# gain_key: the CSV text of each run's gain cell (rows are selected by text).
array gain_key[@SERIES@] = [@GAIN_KEYS@]
array gain_title[@SERIES@] = [@GAIN_TITLES@]
# The panels: column number and axis label, states first, then controls.
array panel_column[@PANELS@] = [@PANEL_COLUMNS@]
array panel_label[@PANELS@] = [@PANEL_LABELS@]
# The distinct desired values of the first output (dashed in the top panel).
array desired[@LEVELS@] = [@DESIRED_LEVELS@]
# The paper shows the early transient: at most the first 50 iterations.
last_iteration = @LAST_ITERATION@
shown = (last_iteration < 50 ? last_iteration : 50)
shown = (shown < 1 ? 1 : shown)
set multiplot layout |panel_column|,1 title sprintf("%s (iterations 0–%d; dashed: %s)", \
    @TASK_TITLE@, shown, @DESIRED_TITLE@) font ",15"
set lmargin 12
set rmargin 4
set xrange [0:shown]
set grid lc rgb "#dddddd"
set format x ""
unset xlabel
set key outside horizontal center top samplen 2 spacing 1 font ",13"
set tmargin 3.5
set bmargin 0.6
do for [p=1:|panel_column|] {
  if (p == 2) { unset key; set tmargin 0.6 }
  if (p == |panel_column|) { set format x "%g"; set xlabel "iteration"; set bmargin 3.5 }
  set ylabel panel_label[p]
  column_p = panel_column[p]
  plot for [i=1:|gain_key|] datafile using 2:(strcol(1) eq gain_key[i] ? column(column_p) : 1/0) \
           with linespoints pt 7 ps 0.6 lw 1.5 lc rgb colour[(i - 1) % 10 + 1] title gain_title[i], \
       for [l=1:(p == 1 ? |desired| : 0)] desired[l] with lines dt 2 lw 1.5 lc rgb "black" \
           title (l == 1 ? @DESIRED_TITLE@ : "")
}
unset multiplot
