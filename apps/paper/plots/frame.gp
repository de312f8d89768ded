# @NAME@.gp: @DESCRIPTION@
# Written by ngrc @VERSION@ beside @NAME@.csv, from the template
# apps/paper/plots/@TEMPLATE@.gp; the series and the settings below were filled
# in from the run's results and configuration.
#
# Regenerate both images by hand, from this folder:
#     cd DIR && gnuplot @NAME@.gp
# writes @NAME@.png and @NAME@.svg beside @NAME@.csv. To write them under
# another base name:  gnuplot -e 'outbase="BASE"' @NAME@.gp

if (!exists("outbase")) outbase = "@NAME@"
datafile = "@NAME@.csv"
set encoding utf8
# The default colour cycle of matplotlib (tab10), which the paper's figures use.
array colour[10] = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", \
                    "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"]
do for [fmt in "png svg"] {
if (fmt eq "png") {
  set terminal pngcairo size @WIDTH@,@HEIGHT@ enhanced font "DejaVu Sans,13" background rgb "white"
} else {
  set terminal svg size @WIDTH@,@HEIGHT@ dynamic enhanced font "DejaVu Sans,13" background rgb "white"
}
reset
set datafile separator ","
set output outbase . "." . fmt
@BODY@
set output
}
