% Reference outputs from Octave's fuzzy-logic-toolkit for .fis files.
%
% Run (Debian: apt-get install octave octave-fuzzy-logic-toolkit; 0.4.6 was used):
%
%   octave --no-gui -q tests/fuzzy/corpus/make_refs_octave.m OUTDIR FILE.fis ...
%
% For every FILE.fis it writes OUTDIR/<parent>__<stem>.ref.csv: a header of
% the input and output names, then 60 rows of inputs and evalfis outputs.
% The inputs are inside each input's range (the toolkit refuses values
% outside it): the two ends, the midpoint, then a deterministic
% low-discrepancy sequence (fractional parts of k * sqrt(prime)).
%
% FLT_PATH=DIR uses the toolkit copied to DIR instead of the installed package
% (for MATLAB's examples: the toolkit refuses a non-integer gbellmf b, which
% MATLAB accepts and which its gbellmf formula handles as is; the copy lifts
% only that check in private/are_mf_params.m).
flt = getenv("FLT_PATH");  % a patched copy of the toolkit (see the header), else the package
if isempty(flt), pkg load fuzzy-logic-toolkit; else, addpath(flt); end
args = argv();
outdir = args{1};
if ~exist(outdir, "dir"), mkdir(outdir); end
primes_ = [2 3 5 7 11 13 17 19 23 29];
for f = 2:numel(args)
  path = args{f};
  try
    fis = readfis(path);
  catch err
    fprintf(2, '%s: the toolkit cannot read it: %s\n', path, err.message);
    continue;
  end
  n_in = numel(fis.input);
  n_out = numel(fis.output);
  lo = zeros(1, n_in); hi = zeros(1, n_in);
  for i = 1:n_in
    lo(i) = fis.input(i).range(1); hi(i) = fis.input(i).range(2);
  end
  X = [lo; hi; (lo + hi) / 2];
  for k = 1:57
    X(end + 1, :) = lo + (hi - lo) .* mod(k * sqrt(primes_(1:n_in)), 1);
  end
  try
    Y = evalfis(X, fis);
  catch err
    fprintf(2, '%s: evalfis fails: %s\n', path, err.message);
    continue;
  end
  [d, stem, ~] = fileparts(path);
  [~, parent, pext] = fileparts(d);
  parent = [parent pext];
  target = fullfile(outdir, [parent '__' stem '.ref.csv']);
  fh = fopen(target, 'w');
  names = {};
  for i = 1:n_in, names{end + 1} = fis.input(i).name; end
  for o = 1:n_out, names{end + 1} = fis.output(o).name; end
  fprintf(fh, '%s\n', strjoin(names, ','));
  for r = 1:rows(X)
    fprintf(fh, '%s\n', strjoin(arrayfun(@(v) sprintf('%.17g', v), [X(r, :) Y(r, :)], 'UniformOutput', false), ','));
  end
  fclose(fh);
  printf('wrote %s\n', target);
end
