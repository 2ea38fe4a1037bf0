function [sys, filters, S] = load_turbotrack(file)
%LOAD_TURBOTRACK  Named state-space models from a turbotrack .mat file.
%   [sys, filters, S] = load_turbotrack('lin.mat') reads a file written by
%   `turbotrack linearize ... --out lin.mat` (or turbotrack.linear.interop.save_model)
%   and returns
%     sys      the engine's linear model, ss(A, B, C, D) with named states, inputs
%              (actuators, then tuners) and outputs (sensors, then thrust), and units;
%     filters  a struct with, where the file holds them,
%              filters.KTF  the Kalman tracking filter as an ss object: input the
%                           normalized sensor residual r, states the augmented state
%                           [dN; tuners], outputs the thrust deviation and the tuners
%                           (xhat' = (Abar - K Cbar) xhat + K r), and its gain K;
%              filters.CTF  the controller tracking filter's gains Ke, Kx;
%     S        every array of the file.
%   The KTF accepts a gain back: KalmanTrackingFilter(..., gain=K) in Python.
S = load(file);
sys = ss(S.A, S.B, S.C, S.D, ...
    'StateName', S.states(:), 'InputName', S.inputs(:), 'OutputName', S.outputs(:));
sys.StateUnit = S.states_units(:);
sys.InputUnit = S.inputs_units(:);
sys.OutputUnit = S.outputs_units(:);
sys.Notes = {sprintf('turbotrack linear model, %s units, H %g m, Ma %g', ...
    S.units, S.alt_m, S.mach)};
filters = struct();
if isfield(S, 'KTF_K')
    n = size(S.KTF_Abar, 1);
    tuners = S.KTF_tuners(:);
    outs = [{'dFn'}; tuners];
    Cout = [S.KTF_Czbar; zeros(numel(tuners), n)];
    Cout(2:end, end-numel(tuners)+1:end) = eye(numel(tuners));
    ktf = ss(S.KTF_Abar - S.KTF_K * S.KTF_Cbar, S.KTF_K, Cout, 0, ...
        'StateName', S.KTF_states(:), 'InputName', strcat('r_', S.KTF_sensors(:)), ...
        'OutputName', outs);
    filters.KTF = struct('sys', ktf, 'K', S.KTF_K);
end
if isfield(S, 'CTF_Ke')
    filters.CTF = struct('Ke', S.CTF_Ke, 'Kx', S.CTF_Kx, ...
        'sensors', {S.CTF_sensors(:)}, 'tuners', {S.CTF_tuners(:)});
end
end
