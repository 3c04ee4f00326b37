#!/usr/bin/perl
# Slice with Slic3r 1.3 at a layer height above 1 mm.
#
#   perl slic3r-layers.pl LAYER_HEIGHT OUT.gcode CONFIG.ini MODEL.stl [MORE.stl ...]
#
# Slic3r 1.3.0 caps the layer height at min(1 mm, nozzle diameter): in
# PrintObject::generate_object_layers the smallest nozzle diameter starts at 1.0, so with a
# 30 mm nozzle and layer_height = 10 the CLI prints a 10 mm first layer and then 1 mm layers.
# Only a per-object layer height range escapes the cap (the GUI's Object Settings > Layers
# table); the CLI has no option for it. This does what the slic3r command does for
# `slic3r --load CONFIG.ini --dont-arrange [--merge] MODEL.stl... -o OUT.gcode`
# (Slic3r::Print::Simple; several models are merged into one plate, one object each), with one
# range [0, 100 m] at LAYER_HEIGHT set on every object, as that table would.
use strict;
use warnings;
use lib "/usr/lib/slic3r/";
use Slic3r;

my ($h, $out, $ini, @in) = @ARGV;
die "usage: $0 LAYER_HEIGHT OUT.gcode CONFIG.ini MODEL.stl [MORE.stl ...]\n" unless @in;
my $config = Slic3r::Config->new_from_defaults;
$config->apply(Slic3r::Config->load($ini));
$config->validate;
my $model = Slic3r::Model->merge(map { Slic3r::Model->read_from_file($_) } @in);
$model->repair;
$_->set_layer_height_ranges([[0, 100000, $h]]) for @{$model->objects};
my $sprint = Slic3r::Print::Simple->new(
    dont_arrange => 1,
    output_file  => $out,
    status_cb    => sub { printf "=> %s\n", $_[1] },
);
$sprint->apply_config($config);
$sprint->set_model($model);
$sprint->export_gcode;
