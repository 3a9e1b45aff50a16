# Plots of docs/benchmarks.md from the data files hec_bench writes.
# Usage: gnuplot -e "datadir='DIR'; outdir='docs/plots'" bench/plots.gp
if (!exists("datadir")) datadir = "bench-data"
if (!exists("outdir")) outdir = "docs/plots"

set terminal svg size 900,560 dynamic enhanced font "sans,12" background rgb "white"
set datafile missing "nan"
set grid
set key outside right top
set style data linespoints

# --- accuracy against spike fraction (spikes.dat: spike%, then one column per row) ---
# Columns: 2 robust, 3 best-pairs, 4 temporal, 5..9 OpenCV Tsai, Park, Horaud, Andreff, Daniilidis, 10 oracle.
set output outdir."/accuracy_spikes.svg"
set title "Rotation error of X against robot pose spikes (endoscope, 100 frames, mean over seeds)"
set xlabel "frames with a pose spike [%]"
set ylabel "rotation error [deg]"
set logscale y
set xtics (0, 10, 20, 30)
f = datadir."/spikes.dat"
plot f u 1:2 t "hec robust" lw 3 pt 7, \
     f u 1:10 t "oracle (true inliers)" lw 2 dt 2 pt 6, \
     f u 1:3 t "hec best-pairs" pt 5, \
     f u 1:4 t "hec temporal" pt 4, \
     f u 1:5 t "OpenCV Tsai" pt 1, \
     f u 1:6 t "OpenCV Park" pt 2, \
     f u 1:7 t "OpenCV Horaud" pt 3, \
     f u 1:8 t "OpenCV Andreff" pt 8, \
     f u 1:9 t "OpenCV Daniilidis" pt 9
unset xtics
set xtics

# --- time against n (speed.dat) ---
# Columns: 1 n, 2 pre-selection, 3 brute, 4 scalable, 5 RANSAC, 6 solve, 7 refine, 8 calibrate(),
# 9 hec calibrate process, 10..14 OpenCV, 15 core RSS, 16 hec RSS, 17..21 OpenCV RSS.
s = datadir."/speed.dat"
set output outdir."/scaling.svg"
set title "Time against frame count (median; 10 % spikes)"
set xlabel "frames n"
set ylabel "time [ms]"
set logscale xy
plot s u 1:9 t "hec calibrate (whole process)" lw 3 pt 7, \
     s u 1:8 t "calibrate() in-process" lw 2 pt 6, \
     s u 1:2 t "pre-selection" dt 2, \
     s u 1:3 t "selection, brute force" dt 2, \
     s u 1:4 t "selection, scalable" dt 2, \
     s u 1:5 t "RANSAC" dt 2, \
     s u 1:6 t "linear solve" dt 2, \
     s u 1:7 t "refinement" dt 2, \
     s u 1:10 t "OpenCV Tsai" lw 2, \
     s u 1:11 t "OpenCV Park" lw 2, \
     s u 1:12 t "OpenCV Horaud" lw 2, \
     s u 1:13 t "OpenCV Andreff" lw 2, \
     s u 1:14 t "OpenCV Daniilidis" lw 2

set output outdir."/memory.svg"
set title "Memory peak of the child process (ru_maxrss)"
set ylabel "peak resident set [MB]"
plot s u 1:16 t "hec calibrate (whole process)" lw 3 pt 7, \
     s u 1:15 t "core stages (probe)" lw 2 pt 6, \
     s u 1:17 t "OpenCV Tsai", \
     s u 1:18 t "OpenCV Park", \
     s u 1:19 t "OpenCV Horaud", \
     s u 1:20 t "OpenCV Andreff", \
     s u 1:21 t "OpenCV Daniilidis"

# --- pair selection (selection_m.dat, selection_k.dat: m, k, brute ms, scalable ms) ---
set output outdir."/selection.svg"
set multiplot layout 1,2 title "Best-pair selection (eq. 10, 11): scalable ball-tree search against brute force"
set key inside left top
set title "k = 2000 pairs, growing motion count m"
set xlabel "motions m"
plot datadir."/selection_m.dat" u 1:3 t "brute force" lw 2, \
     datadir."/selection_m.dat" u 1:4 t "scalable" lw 2
set title "m = 20000 motions, growing pair count k"
set xlabel "selected pairs k"
plot datadir."/selection_k.dat" u 2:4 t "scalable" lw 2, \
     datadir."/selection_k.dat" u 2:3 t "brute force" lw 2 pt 7
unset multiplot
